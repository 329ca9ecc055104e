// "SRTR: Generate Code": what it says and saves for each answer of the
// server's `srtr.generateCode` (lsp/tests/codegen.rs has the server's side),
// and that the command is contributed, offered and registered under a name
// of its own (the language client registers the server's `srtr.generateCode`
// itself: the same name would clash).
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import * as path from "node:path";
import { describe, it } from "node:test";

import {
    GENERATE_CODE_FILES,
    generateArgument,
    generateOutcome,
    refusalMessage,
    rewriteGenerateCommand,
} from "../../src/generate";
import { GENERATE_CODE } from "../../src/lsp_ext";

// test/unit/ here, out/test/ once bundled: both two folders below the extension.
const extensionRoot = path.resolve(__dirname, "..", "..");

describe("generateOutcome", () => {
    it("saves the files the server wrote and says what it generated", () => {
        const hpp = "file:///p/attacker.hpp";
        assert.deepEqual(generateOutcome({ applied: true, summary: "generated `attacker.hpp`", files: [hpp] }), {
            level: "info",
            message: "SRTR: generated `attacker.hpp`",
            save: [hpp],
        });
    });
    it("says so when every file is up to date, and saves nothing", () => {
        assert.deepEqual(
            generateOutcome({ applied: false, summary: "every generated file is up to date", files: [] }),
            { level: "info", message: "SRTR: every generated file is up to date", save: [] },
        );
    });
    it("warns when the editor refused the edit, and saves nothing", () => {
        const outcome = generateOutcome({ applied: false, summary: "generated `a.py`", files: ["file:///p/a.py"] });
        assert.equal(outcome.level, "warning");
        assert.deepEqual(outcome.save, []);
        assert.match(outcome.message, /not written: generated `a\.py`/);
    });
    it("warns when the server knows no such machine", () => {
        assert.equal(generateOutcome(null).level, "warning");
    });
    it("passes the server's refusal on whole", () => {
        assert.equal(
            refusalMessage("the machine has errors; fix them first"),
            "SRTR: no code generated: the machine has errors; fix them first",
        );
    });
});

describe("the Generate Code command", () => {
    const manifest = JSON.parse(readFileSync(path.join(extensionRoot, "package.json"), "utf8")) as {
        contributes: {
            commands: { command: string; title: string; category: string }[];
            menus: { commandPalette: { command: string; when: string }[]; "editor/context": { command: string }[] };
        };
    };
    it("is contributed as SRTR: Generate Code, in the palette and the machine's context menu", () => {
        const command = manifest.contributes.commands.find((c) => c.title === "Generate Code");
        assert.deepEqual(command, { command: "srtr.generateCodeFiles", title: "Generate Code", category: "SRTR" });
        assert.ok(manifest.contributes.menus.commandPalette.some((m) => m.command === "srtr.generateCodeFiles"));
        assert.ok(manifest.contributes.menus["editor/context"].some((m) => m.command === "srtr.generateCodeFiles"));
    });
    it("is registered, under a name other than the server's command", () => {
        const main = readFileSync(path.join(extensionRoot, "src", "main.ts"), "utf8");
        assert.match(main, /register\(GENERATE_CODE_FILES, commands\.generateCode\)/);
        assert.equal(GENERATE_CODE_FILES, "srtr.generateCodeFiles");
        assert.equal(GENERATE_CODE, "srtr.generateCode");
        assert.ok(!manifest.contributes.commands.some((c) => c.command === GENERATE_CODE));
    });
});

describe("the quick fix of codegen-stale", () => {
    const fix = { title: "Generate code", command: "srtr.generateCode", arguments: [{ project: "/p/srtr.toml" }] };
    it("runs the extension's command, which saves, with the server's argument", () => {
        assert.deepEqual(rewriteGenerateCommand(fix), {
            title: "Generate code",
            command: "srtr.generateCodeFiles",
            arguments: [{ project: "/p/srtr.toml" }],
        });
        assert.deepEqual(generateArgument(fix.arguments[0]), { project: "/p/srtr.toml" });
    });
    it("leaves every other command alone", () => {
        const repair = { title: "Repair", command: "srtr.repair", arguments: [] };
        assert.equal(rewriteGenerateCommand(repair), repair);
        assert.equal(generateArgument(undefined), undefined);
        assert.equal(generateArgument({ project: 3 }), undefined);
    });
});
