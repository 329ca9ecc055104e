// "SRTR: Generate Code" in a real VS Code (code-server, headless Chromium)
// with the real `srtr lsp`, on a copy of samples/fig3 whose srtr.toml names
// `[codegen] python = "attacker.py"`, a file not yet there: srtr.toml shows
// `codegen-stale`; the command writes and saves attacker.py (what `srtr
// codegen` writes), and the diagnostic goes; an edit of the machine makes
// the file stale again. Screenshots go to target/e2e-artifacts/codegen/.

import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { cpSync, existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { after, before, describe, it } from "node:test";

import { extensionRoot, launchWorkbench, quietSettings, repoRoot, serverSettings, srtrBinary, stopWorkbench, where } from "./harness.mjs";

const sample = join(repoRoot, "samples", "fig3");
const machine = readFileSync(join(sample, "attacker.rsm"), "utf8");

let vscode;
let page;
let ui;
let copies;

/** samples/fig3 with `[codegen] python = "attacker.py"`; the harness copies it again. */
function sampleWithCodegen() {
    copies = mkdtempSync(join(tmpdir(), "srtr-codegen-"));
    const copy = join(copies, "fig3");
    cpSync(sample, copy, { recursive: true });
    const project = join(copy, "srtr.toml");
    writeFileSync(project, `${readFileSync(project, "utf8")}\n[codegen]\npython = "attacker.py"\n`);
    return copy;
}

/** The problems panel's rows, as text. */
async function problems() {
    return page.locator(".markers-panel .monaco-list-row").allTextContents();
}

describe("VS Code with srtr: Generate Code", { timeout: 300_000 }, () => {
    before(async () => {
        ({ vscode, page, ui } = await launchWorkbench({
            sampleDir: sampleWithCodegen(),
            artifactsName: "codegen",
            vsix: join(extensionRoot, "srtr.vsix"),
            settings: { ...serverSettings(), ...quietSettings },
        }));
    });

    after(async () => {
        await stopWorkbench(vscode, ui);
        if (copies) rmSync(copies, { recursive: true, force: true });
    });

    it("shows the missing generated file as codegen-stale", async () => {
        await ui.openMachine();
        await page.locator(".codelens-decoration", { hasText: "run1 t=5" }).waitFor({ timeout: 60_000 });
        await ui.runCommand("View: Focus Problems (Errors, Warnings, Infos)");
        await page.locator(".markers-panel .monaco-list-row", { hasText: "does not exist" }).waitFor({ timeout: 60_000 });
        assert.ok((await problems()).some((row) => row.includes("attacker.py")), (await problems()).join("\n"));
        await ui.shot("stale");
    });

    it("writes and saves the file the CLI writes, and the diagnostic goes", async () => {
        await page.locator(".explorer-folders-view .monaco-list-row", { hasText: "attacker.rsm" }).click();
        await ui.runCommand("SRTR: Generate Code");
        await page.locator(".notification-toast", { hasText: "SRTR: generated `attacker.py`" }).waitFor({ timeout: 60_000 });
        await ui.shot("generated");
        // The workspace is the harness's copy of the sample.
        const written = join(vscode.workspace, "attacker.py");
        const cli = execFileSync(srtrBinary(), ["codegen", join(vscode.workspace, "attacker.rsm"), "--lang", "python"], {
            encoding: "utf8",
        });
        const onDisk = () => (existsSync(written) ? readFileSync(written, "utf8") : undefined);
        for (let i = 0; i < 300 && onDisk() !== cli; i++) await page.waitForTimeout(100);
        assert.equal(onDisk(), cli);
        await page.locator(".markers-panel .monaco-list-row", { hasText: "does not exist" }).waitFor({ state: "detached", timeout: 60_000 });
    });

    it("marks the file stale again when the machine changes", async () => {
        await page.locator(".tab", { hasText: "attacker.rsm" }).click();
        const at = where(machine, "param kickTimeout = 2");
        await ui.goTo({ line: at.line, column: at.column + "param kickTimeout = 2".length });
        await page.keyboard.type("1");
        await page.keyboard.press("Control+S");
        await page.locator(".markers-panel .monaco-list-row", { hasText: "is not what" }).first().waitFor({ timeout: 60_000 });
        assert.ok((await problems()).some((row) => row.includes("attacker.py")), (await problems()).join("\n"));
        await page.keyboard.press("Control+Z");
        await page.keyboard.press("Control+S");
    });
});
