// The extension in a real VS Code (code-server 4.100.3 = VS Code 1.100.3, in
// headless Chromium) with the real `srtr lsp`, on a copy of samples/fig3, used
// as a person would: open attacker.rsm from the explorer, look at the
// parameters' styles with "Inspect Editor Tokens and Scopes", hover the
// transition, apply the repair code action and save, pick a timestep from the
// palette, type an error. Screenshots go to target/e2e-artifacts/fig3/.

import assert from "node:assert/strict";
import { readdirSync, readFileSync } from "node:fs";
import { join } from "node:path";
import { after, before, describe, it } from "node:test";

import { extensionRoot, launch, quietSettings, repoRoot, srtrBinary, where as whereIn, workbench } from "./harness.mjs";

const sample = join(repoRoot, "samples", "fig3");
const original = readFileSync(join(sample, "attacker.rsm"), "utf8");

/** The 1-based line and column of `text` (the `occurrence`th) in the sample. */
function where(text, occurrence = 0) {
    return whereIn(original, text, occurrence);
}

let vscode;
let page;
let shot, editorPart, closeWidgets, goTo, runCommand, applyCodeAction;

/** The text of the "Inspect Editor Tokens and Scopes" widget at a place. */
async function inspectTokens(place) {
    await goTo(place);
    await runCommand("Developer: Inspect Editor Tokens and Scopes");
    const widget = page.locator(".token-inspect-widget");
    await widget.waitFor({ state: "visible" });
    // The semantic part appears once the server's tokens are in.
    await widget.locator("text=semantic token type").waitFor();
    return widget;
}

/** One row of the inspect widget's tables ("modifiers", "foreground", ...). */
async function row(widget, name) {
    const rows = await widget.locator("tr").all();
    for (const r of rows) {
        const cells = await r.locator("td").allInnerTexts();
        if (cells[0]?.trim() === name) return cells.slice(1).join(" ").trim();
    }
    return undefined;
}

describe("VS Code with srtr", { timeout: 300_000 }, () => {
    before(async () => {
        vscode = await launch({
            sampleDir: sample,
            vsix: join(extensionRoot, "srtr.vsix"),
            settings: {
                "srtr.server.path": srtrBinary(),
                "srtr.trace.server": "verbose",
                // Sent to the server; samples/fig3's [repair] table wins over them.
                "srtr.repair.penalty": 2,
                "srtr.repair.cost": "relative",
                "srtr.repair.timeoutMs": 5000,
                ...quietSettings,
            },
        });
        page = vscode.page;
        ({ shot, editorPart, closeWidgets, goTo, runCommand, applyCodeAction } = workbench(vscode));
        await page.locator(".monaco-workbench").waitFor({ timeout: 60_000 });
    });

    after(async () => {
        if (page) await shot("zz-last").catch(() => undefined);
        await vscode?.stop();
    });

    it("opens attacker.rsm from the explorer and the server answers", async () => {
        await page.locator(".explorer-folders-view .monaco-list-row", { hasText: "attacker.rsm" }).click();
        await page.locator(".monaco-editor .view-lines", { hasText: "machine Attacker" }).waitFor();
        // The lens over `transition` is the server's: it is up and has the project.
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" }).waitFor({ timeout: 60_000 });
        // Semantic tokens are in: the repairable parameter is bold and underlined.
        await page.locator(".view-line span.mtkb.mtku", { hasText: /^maxDist$/ }).first().waitFor();
        await shot("01-opened");
    });

    it("colours repairable and unrepairable parameters differently", async () => {
        const repairable = await inspectTokens(where("maxDist"));
        assert.equal(await row(repairable, "semantic token type"), "parameter");
        const modifiers = await row(repairable, "modifiers");
        assert.match(modifiers, /\brepairable\b/);
        assert.doesNotMatch(modifiers, /\bunrepairable\b/);
        const repairableStyle = { foreground: await row(repairable, "foreground"), fontStyle: await row(repairable, "font style") };
        await shot("02-inspect-maxDist");
        await shot("02-inspect-maxDist-editor", editorPart());
        await closeWidgets();

        const unrepairable = await inspectTokens(where("viewAng"));
        assert.equal(await row(unrepairable, "semantic token type"), "parameter");
        assert.match(await row(unrepairable, "modifiers"), /\bunrepairable\b/);
        const unrepairableStyle = { foreground: await row(unrepairable, "foreground"), fontStyle: await row(unrepairable, "font style") };
        await shot("03-inspect-viewAng");
        await closeWidgets();

        // The extension's default rules apply in the default dark theme.
        assert.match(repairableStyle.foreground ?? "", /#4EC96B/i, JSON.stringify(repairableStyle));
        assert.match(repairableStyle.fontStyle ?? "", /bold/);
        assert.match(repairableStyle.fontStyle ?? "", /underline/);
        assert.match(unrepairableStyle.foreground ?? "", /#E2954A/i, JSON.stringify(unrepairableStyle));
        assert.match(unrepairableStyle.fontStyle ?? "", /italic/);
        // And they show: the spans of the two parameters are styled apart.
        await page.locator(".view-line span.mtki", { hasText: /^viewAng$/ }).first().waitFor();
        await goTo({ line: 1, column: 1 });
        await shot("04-repairability", editorPart());
    });

    it("hovers the residual at the selected timestep (t=5)", async () => {
        await goTo(where("return KICK"));
        await page.keyboard.press("Control+K");
        await page.keyboard.press("Control+I");
        const hover = page.locator(".monaco-hover:not(.hidden)", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" });
        await hover.waitFor();
        const text = await hover.innerText();
        assert.match(text, /Residual/);
        assert.match(text, /50 < maxDist/);
        await shot("05-residual-hover");
        await shot("05-residual-hover-editor", editorPart());
        await closeWidgets();
    });

    it("applies the repair code action and saves: only maxDist changes", async () => {
        await goTo(where("transition {"));
        await applyCodeAction("Repair parameters from 1 correction", async () => {
            await shot("08-repair-action");
            await shot("08-repair-action-editor", editorPart());
        });
        // The edit is computed when the action is resolved, then applied.
        // (Monaco renders spaces as no-break spaces: match them with \s.)
        const repaired = page.locator(".view-line", { hasText: /param\s+maxDist\s+=\s+80\.\d+\s+in\s+\[0,\s+500\]/ });
        await repaired.waitFor({ timeout: 60_000 });
        await page.keyboard.press("Control+S");
        await page.locator(".tab.active:not(.dirty)", { hasText: "attacker.rsm" }).waitFor();
        // The correction now holds, and the lens says so.
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → KICK, expected KICK ✓" }).waitFor();
        await goTo({ line: 1, column: 1 });
        await shot("09-repaired");
        await shot("09-repaired-editor", editorPart());

        const saved = readFileSync(join(vscode.workspace, "attacker.rsm"), "utf8");
        const before = original.split("\n");
        const after = saved.split("\n");
        assert.equal(after.length, before.length);
        const changed = before.map((line, i) => [line, after[i]]).filter(([a, b]) => a !== b);
        assert.equal(changed.length, 1, JSON.stringify(changed));
        const [oldLine, newLine] = changed[0];
        const match = /^(\s*param maxDist = )(\d+(?:\.\d+)?)( in \[0, 500\];.*)$/.exec(newLine);
        assert.ok(match, newLine);
        assert.equal(oldLine, `${match[1]}80${match[3]}`, "only the literal changed");
        const value = Number(match[2]);
        assert.ok(value > 80 && value <= 80.08, `maxDist = ${value}`);
    });

    it("shows the selection in the status bar and changes it from the palette", async () => {
        const status = page.locator(".statusbar-item", { hasText: /run1:\d+/ });
        await status.waitFor();
        assert.match(await status.innerText(), /run1:5 GOTO/);
        await runCommand("SRTR: Select Trace Timestep");
        const input = page.locator(".quick-input-widget input");
        await page.locator(".quick-input-widget .monaco-list-row", { hasText: "recorded GOTO, expected KICK" }).waitFor();
        await shot("06-timestep-pick");
        await input.fill("run1 t=2");
        const item = page.locator(".quick-input-widget .monaco-list-row", { hasText: "run1 t=2" }).first();
        await item.waitFor();
        await item.click();
        await page.locator(".statusbar-item", { hasText: "run1:2 GOTO" }).waitFor();
        // The lens follows the server's selection.
        await page.locator(".codelens-decoration", { hasText: "run1 t=2: GOTO → GOTO" }).waitFor();
        await shot("07-timestep-selected");
    });

    it("opens the timestep pick from the lens over transition", async () => {
        await page.locator(".codelens-decoration a", { hasText: "run1 t=2: GOTO → GOTO" }).click();
        const title = page.locator(".quick-input-widget .quick-input-title", { hasText: "SRTR: Select Trace Timestep" });
        await title.waitFor();
        await page.locator(".quick-input-widget input").fill("run1 t=7");
        await page.locator(".quick-input-widget .monaco-list-row", { hasText: "run1 t=7" }).first().click();
        await page.locator(".statusbar-item", { hasText: "run1:7 GOTO" }).waitFor();
    });

    it("shows the residual at the selected timestep as a read-only document", async () => {
        await runCommand("SRTR: Show Residual");
        const residual = page.locator(".monaco-editor .view-lines", { hasText: "run1 t=7: GOTO →" });
        await residual.waitFor();
        assert.match(await residual.innerText(), /The\s+residual\s+transition\s+function/);
        await page.locator(".tab", { hasText: "attacker residual.rsm" }).waitFor();
        await shot("11-residual-document");
    });

    it("adds a correction at the selected timestep to srtr.toml and saves it", async () => {
        const project = join(vscode.workspace, "srtr.toml");
        const before = readFileSync(project, "utf8");
        await goTo({ line: 1, column: 1 });
        await runCommand("SRTR: Add Correction at Selected Timestep");
        const state = page.locator(".quick-input-widget .monaco-list-row", { hasText: "KICK" }).first();
        await state.waitFor();
        await page.locator(".quick-input-widget .quick-input-title", { hasText: "at run1 t=7" }).waitFor();
        await shot("12-add-correction");
        await state.click();
        await page.locator(".notification-toast", { hasText: "added a correction at run1 t=7: expect KICK" }).waitFor();
        const after = readFileSync(project, "utf8");
        assert.ok(after.startsWith(before), after);
        assert.equal(after.slice(before.length), '\n[[corrections]]\ntrace = "run1"\nt = 7\nexpect = "KICK"\n');
        // The server reads the new project: the lens now shows the correction.
        await page.locator(".codelens-decoration", { hasText: "run1 t=7: GOTO → KICK, expected KICK ✓" }).waitFor();
    });

    it("runs the repair from the palette and says why nothing changes", async () => {
        await runCommand("SRTR: Repair Parameters");
        // maxDist is repaired already and the new correction holds: the
        // server says there is nothing to do, and the extension shows why.
        const toast = page.locator(".notification-toast", { hasText: /SRTR: (repaired|no repair): / }).last();
        await toast.waitFor({ timeout: 60_000 });
        assert.match(await toast.innerText(), /SRTR: no repair: .*holds/);
        await shot("12b-repair-command");
    });

    it("shows a diagnostic for a typed error", async () => {
        const kick = where("return KICK");
        await goTo({ line: kick.line, column: kick.column + "return KICK".length });
        await page.keyboard.type("X");
        await page.locator(".view-line", { hasText: "return KICKX;" }).waitFor();
        await page.locator(".monaco-editor .squiggly-error").first().waitFor();
        const problems = page.locator("#status\\.problems");
        await problems.waitFor();
        await page.keyboard.press("Control+Shift+M");
        const marker = page.locator(".markers-panel .monaco-list-row", { hasText: "KICKX" }).first();
        await marker.waitFor();
        assert.match(await marker.innerText(), /KICKX/);
        assert.match(await problems.innerText(), /[1-9]/);
        await shot("10-diagnostic");
    });

    it("keeps the two kinds of parameter apart in the default light theme", async () => {
        // Undo the typo: the machine is valid again and its tokens repairable.
        await page.locator(".monaco-editor .view-lines").first().click();
        await page.keyboard.press("Control+Z");
        await page.locator(".view-line", { hasText: /return\s+KICK;/ }).first().waitFor();
        await runCommand("Preferences: Color Theme");
        await page.locator(".quick-input-widget input").fill("Default Light Modern");
        await page.locator(".quick-input-widget .monaco-list-row", { hasText: "Default Light Modern" }).first().click();
        await page.locator(".monaco-workbench.vs").waitFor();
        await page.locator(".view-line span.mtkb.mtku", { hasText: /^maxDist$/ }).first().waitFor();
        const repairable = await inspectTokens(where("maxDist"));
        assert.match((await row(repairable, "foreground")) ?? "", /#1A7F37/i);
        await closeWidgets();
        const unrepairable = await inspectTokens(where("viewAng"));
        assert.match((await row(unrepairable, "foreground")) ?? "", /#B35900/i);
        await closeWidgets();
        await goTo({ line: 1, column: 1 });
        await shot("13-repairability-light", editorPart());
    });

    it("sends the repair settings at start and with every change of settings", () => {
        // The protocol log ("srtr.trace.server": "verbose") of the output channel.
        const logs = join(vscode.userData, "logs");
        const log = readdirSync(logs, { recursive: true }).find((p) => String(p).endsWith("SRTR Language Server.log"));
        assert.ok(log, "no log of the SRTR Language Server output");
        const text = readFileSync(join(logs, String(log)), "utf8");
        const repair = /"repair": \{\s*"penalty": 2,\s*"cost": "relative",\s*"timeoutMs": 5000\s*\}/;
        const initialize = text.slice(text.indexOf("Sending request 'initialize"));
        assert.match(initialize.slice(0, initialize.indexOf("[Trace")), /"initializationOptions": \{\s*"repair"/);
        assert.match(initialize, repair);
        const change = text.slice(text.indexOf("Sending notification 'workspace/didChangeConfiguration'"));
        assert.match(change.slice(0, 600), /"settings": \{\s*"srtr": \{/);
        assert.match(change.slice(0, 600), repair);
    });
});
