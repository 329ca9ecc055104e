// What to do with Even Better TOML's `evenBetterToml.schema.associations`
// (the user's settings) so that srtr.toml gets srtr's schema, without ever
// taking away a mapping the user wrote. Pure: the setting's value, what the
// extension wrote before and the schema wanted go in, the change comes out;
// toml_schema.ts reads and writes them.
//
// The extension owns the key only while its value is the URI it wrote last
// (remembered in its global state): a key that is absent, or still ours,
// may be set; any other value is the user's and stays.

/** The key: a regex Even Better TOML matches against a document's URI. */
export const ASSOCIATION_KEY = "(^|/)srtr\\.toml$";

export interface AssociationInput {
    /** The Global (user) value of `evenBetterToml.schema.associations`; undefined when unset. */
    associations: unknown;
    /** The URI the extension wrote under the key before, if it did. */
    written: string | undefined;
    /** The schema's URI to map the key to, or undefined to take the extension's mapping away. */
    schema: string | undefined;
}

/** Why nothing is written. */
export type Unchanged =
    /** The key maps to the wanted schema, and the extension put it there. */
    | "current"
    /** The key maps to something the extension did not write: the user's choice. */
    | "user"
    /** Asked to take the mapping away, and there is none of the extension's. */
    | "none"
    /** The setting is not an object (a hand-edited mistake): not ours to repair. */
    | "malformed";

export type AssociationChange =
    | { kind: "unchanged"; reason: Unchanged }
    /**
     * Set the setting's Global value to `associations` (undefined removes the
     * setting) and remember `written` as the extension's (undefined: nothing).
     */
    | { kind: "write"; associations: Record<string, unknown> | undefined; written: string | undefined };

function isRecord(value: unknown): value is Record<string, unknown> {
    return typeof value === "object" && value !== null && !Array.isArray(value);
}

export function associationChange({ associations, written, schema }: AssociationInput): AssociationChange {
    if (associations !== undefined && !isRecord(associations)) return { kind: "unchanged", reason: "malformed" };
    const current = associations?.[ASSOCIATION_KEY];
    const ours = current !== undefined && current === written;
    if (schema !== undefined) {
        if (current !== undefined && !ours) return { kind: "unchanged", reason: "user" };
        if (current === schema) return { kind: "unchanged", reason: "current" };
        return { kind: "write", associations: { ...associations, [ASSOCIATION_KEY]: schema }, written: schema };
    }
    if (!ours || associations === undefined) return { kind: "unchanged", reason: current === undefined ? "none" : "user" };
    const rest = Object.fromEntries(Object.entries(associations).filter(([key]) => key !== ASSOCIATION_KEY));
    return { kind: "write", associations: Object.keys(rest).length > 0 ? rest : undefined, written: undefined };
}
