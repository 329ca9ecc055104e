// The picture panels in a real VS Code (code-server, headless Chromium) with
// the real `srtr lsp`, on a copy of samples/fig3: "SRTR: Show State Graph"
// shows every state and a click on one goes to its declaration; "SRTR: Show
// Timeline" shows the columns, a click on one selects that timestep (the
// status bar follows) and the toggle draws before and after the repair; an
// error typed in the machine replaces the picture with the server's message.
// Screenshots go to target/e2e-artifacts/pictures/.

import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { after, before, describe, it } from "node:test";

import { extensionRoot, launch, quietSettings, repoRoot, srtrBinary, where, workbench } from "./harness.mjs";

const sample = join(repoRoot, "samples", "fig3");
const machine = readFileSync(join(sample, "attacker.rsm"), "utf8");

let vscode;
let page;
let ui;

/**
 * The page inside the webview in front. A webview is an iframe
 * (`iframe.webview`) holding another (`#active-frame`) with the content; a
 * hidden panel's iframe may linger, so take the visible one.
 */
function webview() {
    return page.locator("iframe.webview").filter({ visible: true }).contentFrame().locator("#active-frame").contentFrame();
}

describe("VS Code with srtr: the state graph and the timeline", { timeout: 300_000 }, () => {
    before(async () => {
        vscode = await launch({
            sampleDir: sample,
            artifactsName: "pictures",
            vsix: join(extensionRoot, "srtr.vsix"),
            settings: { "srtr.server.path": srtrBinary(), "srtr.trace.server": "verbose", ...quietSettings },
        });
        page = vscode.page;
        ui = workbench(vscode);
        await page.locator(".monaco-workbench").waitFor({ timeout: 60_000 });
    });

    after(async () => {
        if (page) await ui.shot("zz-last").catch(() => undefined);
        await vscode?.stop();
    });

    it("opens attacker.rsm and the server answers", async () => {
        await page.locator(".explorer-folders-view .monaco-list-row", { hasText: "attacker.rsm" }).click();
        await page.locator(".monaco-editor .view-lines", { hasText: "machine Attacker" }).waitFor();
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" }).waitFor({ timeout: 60_000 });
    });

    it("shows the state graph beside the machine", async () => {
        await ui.runCommand("SRTR: Show State Graph");
        await page.locator(".tab", { hasText: "State Graph: attacker.rsm" }).waitFor();
        const graph = webview();
        for (const name of ["START", "GOTO", "KICK", "END"]) {
            await graph.locator(`.picture g.srtr-state[data-state="${name}"]`).waitFor();
        }
        // Scaled to the panel's width: give it the window for the picture.
        await page.locator(".tab", { hasText: "State Graph: attacker.rsm" }).click();
        await ui.runCommand("View: Toggle Maximize Editor Group");
        await ui.shot("graph");
        await ui.runCommand("View: Toggle Maximize Editor Group");
        await page.locator(".monaco-editor .view-lines", { hasText: "machine Attacker" }).waitFor();
    });

    it("goes to a state's declaration when it is clicked", async () => {
        await ui.goTo({ line: 20, column: 1 });
        // The label is drawn over the box: a person clicks the name.
        await webview().locator(".picture svg text", { hasText: /^KICK$/ }).click();
        // `states START, GOTO, KICK, END;` is line 3; KICK is selected there.
        await page.locator(".statusbar", { hasText: /Ln 3, Col \d+ \(4 selected\)/ }).waitFor();
    });

    it("shows the timeline, and a click on a column selects that timestep", async () => {
        await ui.runCommand("SRTR: Show Timeline");
        await page.locator(".tab", { hasText: "Timeline: attacker.rsm" }).waitFor();
        const timeline = webview();
        await timeline.locator('.picture g.srtr-step[data-t="5"]').waitFor();
        assert.equal(await timeline.locator(".picture g.srtr-step.changed").count(), 0);
        await ui.shot("timeline");
        await timeline.locator('.picture g.srtr-step[data-t="2"]').click();
        await page.locator(".statusbar-item", { hasText: "run1:2 GOTO" }).waitFor();
        // The timeline is drawn again with t=2 marked as selected.
        await webview().locator('.picture[data-selected-t="2"]').waitFor();
    });

    it("draws before and after the repair when asked", async () => {
        await webview().locator("button", { hasText: "Before and after repair" }).click();
        const changed = webview().locator(".picture g.srtr-step.changed");
        await changed.first().waitFor({ timeout: 60_000 });
        assert.ok((await changed.count()) > 0);
        await webview().locator(".caption", { hasText: "before and after the repair (repaired)" }).waitFor();
        await ui.shot("timeline-repaired");
    });

    it("shows the server's message instead of a picture while the machine has errors", async () => {
        const kick = where(machine, "return KICK");
        await ui.goTo({ line: kick.line, column: kick.column + "return KICK".length });
        await page.keyboard.type("X");
        await webview().locator(".error", { hasText: "the machine has errors; fix them to see its timeline" }).waitFor();
        await ui.shot("timeline-error");
        await page.keyboard.press("Control+Z");
        await webview().locator('.picture g.srtr-step[data-t="5"]').waitFor();
    });
});
