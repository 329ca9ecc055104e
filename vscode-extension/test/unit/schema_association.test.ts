// What the extension writes into Even Better TOML's
// `evenBetterToml.schema.associations`: srtr.toml's schema where the key is
// free or the extension's own, the user's mapping never, and when turned
// off only what it wrote taken away; every other key as it was.
import assert from "node:assert/strict";
import { describe, it } from "node:test";

import { ASSOCIATION_KEY, associationChange } from "../../src/schema_association";

const SCHEMA = "file:///home/u/.config/Code/User/globalStorage/srtr.srtr/srtr.toml.schema.json";
/** What an earlier install wrote (another user-data folder, say). */
const EARLIER = "file:///home/u/.vscode-server/data/User/globalStorage/srtr.srtr/srtr.toml.schema.json";
const USERS = "file:///home/u/schemas/my-srtr.json";
const OTHER = { "(^|/)Cargo\\.toml$": "https://json.schemastore.org/cargo.json" };

describe("associationChange, turned on", () => {
    it("sets the key when the setting is unset", () => {
        assert.deepEqual(associationChange({ associations: undefined, written: undefined, schema: SCHEMA }), {
            kind: "write",
            associations: { [ASSOCIATION_KEY]: SCHEMA },
            written: SCHEMA,
        });
    });

    it("sets the key beside the other keys, which stay as they are", () => {
        const change = associationChange({ associations: OTHER, written: undefined, schema: SCHEMA });
        assert.deepEqual(change, { kind: "write", associations: { ...OTHER, [ASSOCIATION_KEY]: SCHEMA }, written: SCHEMA });
    });

    it("writes nothing when the key is its own and current", () => {
        const associations = { ...OTHER, [ASSOCIATION_KEY]: SCHEMA };
        assert.deepEqual(associationChange({ associations, written: SCHEMA, schema: SCHEMA }), { kind: "unchanged", reason: "current" });
    });

    it("keeps the user's own mapping", () => {
        const associations = { ...OTHER, [ASSOCIATION_KEY]: USERS };
        assert.deepEqual(associationChange({ associations, written: undefined, schema: SCHEMA }), { kind: "unchanged", reason: "user" });
        // Also after the extension wrote the key once and the user replaced it.
        assert.deepEqual(associationChange({ associations, written: SCHEMA, schema: SCHEMA }), { kind: "unchanged", reason: "user" });
    });

    it("keeps a mapping to its schema that it did not write", () => {
        // The user pointed at the copy by hand: theirs, so not taken away later either.
        const associations = { [ASSOCIATION_KEY]: SCHEMA };
        assert.deepEqual(associationChange({ associations, written: undefined, schema: SCHEMA }), { kind: "unchanged", reason: "user" });
    });

    it("replaces a stale URI it wrote earlier", () => {
        const associations = { ...OTHER, [ASSOCIATION_KEY]: EARLIER };
        assert.deepEqual(associationChange({ associations, written: EARLIER, schema: SCHEMA }), {
            kind: "write",
            associations: { ...OTHER, [ASSOCIATION_KEY]: SCHEMA },
            written: SCHEMA,
        });
    });

    it("sets the key again when the user took it out", () => {
        assert.deepEqual(associationChange({ associations: OTHER, written: SCHEMA, schema: SCHEMA }), {
            kind: "write",
            associations: { ...OTHER, [ASSOCIATION_KEY]: SCHEMA },
            written: SCHEMA,
        });
    });

    it("leaves a setting that is not an object alone", () => {
        for (const associations of ["file:///x.json", ["a"], null, 3]) {
            assert.deepEqual(associationChange({ associations, written: SCHEMA, schema: SCHEMA }), { kind: "unchanged", reason: "malformed" });
        }
    });
});

describe("associationChange, turned off", () => {
    it("removes its own mapping and keeps the other keys", () => {
        const associations = { ...OTHER, [ASSOCIATION_KEY]: SCHEMA };
        assert.deepEqual(associationChange({ associations, written: SCHEMA, schema: undefined }), {
            kind: "write",
            associations: OTHER,
            written: undefined,
        });
    });

    it("removes the whole setting when its mapping was the only key", () => {
        const associations = { [ASSOCIATION_KEY]: SCHEMA };
        assert.deepEqual(associationChange({ associations, written: SCHEMA, schema: undefined }), {
            kind: "write",
            associations: undefined,
            written: undefined,
        });
    });

    it("keeps the user's mapping", () => {
        const associations = { ...OTHER, [ASSOCIATION_KEY]: USERS };
        assert.deepEqual(associationChange({ associations, written: SCHEMA, schema: undefined }), { kind: "unchanged", reason: "user" });
        assert.deepEqual(associationChange({ associations, written: undefined, schema: undefined }), { kind: "unchanged", reason: "user" });
    });

    it("writes nothing when there is no mapping", () => {
        assert.deepEqual(associationChange({ associations: undefined, written: undefined, schema: undefined }), { kind: "unchanged", reason: "none" });
        assert.deepEqual(associationChange({ associations: OTHER, written: SCHEMA, schema: undefined }), { kind: "unchanged", reason: "none" });
    });
});

describe("ASSOCIATION_KEY", () => {
    // Even Better TOML matches the key, a regex, against the document's URI.
    const key = new RegExp(ASSOCIATION_KEY);

    it("matches srtr.toml in any folder, and only srtr.toml", () => {
        assert.match("file:///work/samples/fig3/srtr.toml", key);
        assert.match("srtr.toml", key);
        assert.doesNotMatch("file:///work/samples/fig3/my-srtr.toml", key);
        assert.doesNotMatch("file:///work/srtrxtoml", key);
        assert.doesNotMatch("file:///work/srtr.toml.bak", key);
    });
});
