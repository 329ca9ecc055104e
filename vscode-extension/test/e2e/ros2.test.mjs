// The extension in a real VS Code (code-server, headless Chromium) with the
// real `srtr lsp`, on a copy of samples/ros2: the fig3 attacker over a
// rosbag2 recording, its parameters deployed in config/attacker.yaml. As
// README's "From a ROS 2 bag" has a user do it in the editor: open the
// machine, read the lens and the hover from the bag, pick a timestep (each
// tick shows its time), apply the repair code action, save all; the
// machine and the parameters file change together; complete a state; format
// the machine, and find srtr no formatter of the YAML. Screenshots go to
// target/e2e-artifacts/ros2/.

import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { after, before, describe, it } from "node:test";

import { extensionRoot, launchWorkbench, quietSettings, repoRoot, serverSettings, srtrBinary, stopWorkbench, where } from "./harness.mjs";

const sample = join(repoRoot, "samples", "ros2");
const machine = readFileSync(join(sample, "attacker.rsm"), "utf8");
const parameters = readFileSync(join(sample, "config", "attacker.yaml"), "utf8");

let vscode;
let page;
let ui;

describe("VS Code with srtr on a ROS 2 recording", { timeout: 300_000 }, () => {
    before(async () => {
        ({ vscode, page, ui } = await launchWorkbench({
            sampleDir: sample,
            vsix: join(extensionRoot, "srtr.vsix"),
            settings: { ...serverSettings(), ...quietSettings },
        }));
    });

    after(async () => {
        await stopWorkbench(vscode, ui);
    });

    it("opens attacker.rsm and answers from the bag", async () => {
        await ui.openMachine();
        // The correction by time (5.0 s) is the tick t=5 of the recording.
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" }).waitFor({ timeout: 60_000 });
        await ui.goTo(where(machine, "return KICK"));
        await page.keyboard.press("Control+K");
        await page.keyboard.press("Control+I");
        const hover = page.locator(".monaco-hover:not(.hidden)", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" });
        await hover.waitFor();
        assert.match(await hover.innerText(), /maxDist/);
        await ui.shot("01-residual-hover");
        await ui.closeWidgets();
    });

    it("shows each tick's time in the timestep pick", async () => {
        await ui.runCommand("SRTR: Select Trace Timestep");
        const tick = page.locator(".quick-input-widget .monaco-list-row", { hasText: "at 2.000 s" }).first();
        await tick.waitFor();
        assert.match(await tick.innerText(), /run1 t=2/);
        await ui.shot("02-timestep-pick");
        await page.keyboard.press("Escape");
    });

    it("repairs the machine and its deployed parameters file in one edit", async () => {
        await ui.goTo(where(machine, "transition {"));
        await ui.applyCodeAction("Repair parameters from 1 correction");
        const repaired = page.locator(".view-line", { hasText: /param\s+maxDist\s+=\s+80\.\d+\s+in\s+\[0,\s+500\]/ });
        await repaired.waitFor({ timeout: 60_000 });
        // The parameters file was edited too (not open, so dirty in the
        // background): save everything.
        await ui.runCommand("File: Save All");
        await page.locator(".tab.active:not(.dirty)", { hasText: "attacker.rsm" }).waitFor();
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → KICK, expected KICK ✓" }).waitFor();
        await ui.shot("03-repaired");

        const savedMachine = readFileSync(join(vscode.workspace, "attacker.rsm"), "utf8");
        const match = /param maxDist = (80\.\d+) in/.exec(savedMachine);
        assert.ok(match, savedMachine);
        const value = match[1];
        assert.ok(Number(value) > 80 && Number(value) <= 80.08, `maxDist = ${value}`);
        assert.equal(savedMachine, machine.replace("param maxDist = 80 in", `param maxDist = ${value} in`));
        // The YAML gets the same decimals and keeps every other byte.
        let savedParameters = "";
        for (let i = 0; i < 50 && savedParameters !== parameters.replace("max_dist: 80.0", `max_dist: ${value}`); i++) {
            savedParameters = readFileSync(join(vscode.workspace, "config", "attacker.yaml"), "utf8");
            await new Promise((r) => setTimeout(r, 100));
        }
        assert.equal(savedParameters, parameters.replace("max_dist: 80.0", `max_dist: ${value}`));
    });

    it("completes a state after `return`, and the accepted item changes the text", async () => {
        await page.locator(".monaco-editor .view-lines").first().click();
        const place = where(machine, "    return state;");
        await ui.goTo({ line: place.line, column: place.column + "    return state;".length });
        await page.keyboard.press("Enter");
        await page.keyboard.type("return KI");
        await page.keyboard.press("Control+Space");
        const item = page.locator(".suggest-widget .monaco-list-row", { hasText: "KICK" }).first();
        await item.waitFor();
        // The detail the server gives: the kind of name it is.
        await page.locator(".suggest-widget .monaco-list-row.focused", { hasText: "KICK" }).waitFor();
        await ui.shot("05-completion");
        await page.keyboard.press("Enter");
        await page.locator(".view-line", { hasText: /^\s*return\s+KICK$/ }).waitFor();
        await page.keyboard.type(";");
        await page.keyboard.press("Control+S");
        await page.locator(".tab.active:not(.dirty)", { hasText: "attacker.rsm" }).waitFor();
        const saved = readFileSync(join(vscode.workspace, "attacker.rsm"), "utf8");
        assert.ok(saved.includes("    return state;\n    return KICK;\n"), saved);
        await ui.closeWidgets();
    });

    it("reports no drift between the machine and the parameters file", async () => {
        await page.keyboard.press("Control+Shift+M");
        const panel = page.locator(".markers-panel");
        await panel.waitFor();
        // Only viewAng's note: no param-drift on either file.
        await page.locator(".markers-panel .monaco-list-row", { hasText: "viewAng" }).first().waitFor();
        assert.doesNotMatch(await panel.innerText(), /deployed/);
        await ui.shot("04-problems");
    });

    it("formats the machine, and is no formatter of the parameters file", async () => {
        // "Format Document" from the palette (not "Format Document With...").
        const formatDocument = async () => {
            await page.keyboard.press("F1");
            const input = page.locator(".quick-input-widget input");
            await input.waitFor({ state: "visible" });
            await input.fill(">Format Document");
            const row = page
                .locator(".quick-input-widget .monaco-list-row")
                .filter({ hasText: /Format Document(?!\s*With)/ })
                .first();
            await row.waitFor({ state: "visible" });
            await row.click();
        };
        // A line of the machine indented too far comes back; saved, the
        // machine is what `srtr fmt` calls canonical.
        await page.locator(".tab", { hasText: "attacker.rsm" }).click();
        const path = join(vscode.workspace, "attacker.rsm");
        await ui.goTo(where(readFileSync(path, "utf8"), "param kickTimeout"));
        await page.keyboard.type("    ");
        await page.locator(".tab.active.dirty", { hasText: "attacker.rsm" }).waitFor();
        await formatDocument();
        await page.locator(".view-line", { hasText: /^\s{2}param\s+kickTimeout/ }).waitFor();
        await page.keyboard.press("Control+S");
        await page.locator(".tab.active:not(.dirty)", { hasText: "attacker.rsm" }).waitFor();
        execFileSync(srtrBinary(), ["fmt", "--check", path], { stdio: "pipe" });
        assert.match(readFileSync(path, "utf8"), /\n {2}param kickTimeout = 2;\n/);

        // The parameters file: srtr shows drift on it but does not format
        // YAML, so VS Code has no formatter for it.
        await page.keyboard.press("Control+P");
        const open = page.locator(".quick-input-widget input");
        await open.waitFor({ state: "visible" });
        await open.fill("attacker.yaml");
        await page.locator(".quick-input-widget .monaco-list-row", { hasText: "attacker.yaml" }).first().waitFor();
        await page.keyboard.press("Enter");
        await page.locator(".tab.active", { hasText: "attacker.yaml" }).waitFor();
        await page.locator(".monaco-editor .view-lines", { hasText: "max_dist" }).first().click();
        await formatDocument();
        const dialog = page.locator(".monaco-dialog-box", { hasText: /There is no formatter for 'yaml' files installed/ });
        await dialog.waitFor();
        await ui.shot("06-no-yaml-formatter");
        await dialog.getByRole("button", { name: "Cancel" }).click();
        await dialog.waitFor({ state: "hidden" });
    });
});
