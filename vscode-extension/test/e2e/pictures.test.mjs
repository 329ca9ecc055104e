// The picture panels in a real VS Code (code-server, headless Chromium) with
// the real `srtr lsp`, on a copy of samples/fig3 with a second trace, run2:
// "SRTR: Show State Graph" shows every state with the path of the selected
// timestep's trace drawn over it (run2's once one of its timesteps is
// selected), and a click on a state goes to its declaration; "SRTR: Show
// Timeline" shows the columns, a click on one selects that timestep (the
// status bar follows) and the toggle draws before and after the repair; an
// error typed in the machine replaces the picture with the server's message.
// Screenshots go to target/e2e-artifacts/pictures/.

import assert from "node:assert/strict";
import { cpSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { after, before, describe, it } from "node:test";

import { extensionRoot, launchWorkbench, quietSettings, repoRoot, serverSettings, stopWorkbench, where } from "./harness.mjs";

const sample = join(repoRoot, "samples", "fig3");
const machine = readFileSync(join(sample, "attacker.rsm"), "utf8");

let vscode;
let page;
let ui;
/** The folder of the sample's copy. */
let copies;

/**
 * samples/fig3 with a second trace, run2: run1's first three timesteps
 * (START, GOTO, GOTO) and no correction. Written before VS Code starts, so
 * that the server has it from the first: a project changed on disk is
 * reloaded a moment later, and a pick opened before that lacks run2.
 */
function sampleWithRun2() {
    copies = mkdtempSync(join(tmpdir(), "srtr-pictures-"));
    const copy = join(copies, "fig3");
    cpSync(sample, copy, { recursive: true });
    const run1 = readFileSync(join(copy, "traces", "run1.jsonl"), "utf8");
    writeFileSync(join(copy, "traces", "run2.jsonl"), run1.split("\n").slice(0, 3).join("\n") + "\n");
    const project = join(copy, "srtr.toml");
    const text = readFileSync(project, "utf8");
    const withRun2 = text.replace(/^run1 = "traces\/run1\.jsonl"$/m, '$&\nrun2 = "traces/run2.jsonl"');
    assert.notEqual(withRun2, text);
    writeFileSync(project, withRun2);
    return copy;
}

/**
 * The page inside the webview in front. A webview is an iframe
 * (`iframe.webview`) holding another (`#active-frame`) with the content; a
 * hidden panel's iframe may linger, so take the visible one.
 */
function webview() {
    return page.locator("iframe.webview").filter({ visible: true }).contentFrame().locator("#active-frame").contentFrame();
}

/** The WCAG relative luminance of a CSS `rgb()` or `rgba()` colour. */
function luminance(colour) {
    const [r, g, b] = colour
        .match(/[\d.]+/g)
        .slice(0, 3)
        .map((c) => {
            const s = Number(c) / 255;
            return s <= 0.03928 ? s / 12.92 : ((s + 0.055) / 1.055) ** 2.4;
        });
    return 0.2126 * r + 0.7152 * g + 0.0722 * b;
}

/** The WCAG contrast ratio of two colours (1 to 21). */
function contrast(a, b) {
    const [light, dark] = [luminance(a), luminance(b)].sort((x, y) => y - x);
    return (light + 0.05) / (dark + 0.05);
}

/**
 * The colours of the picture in front, as the theme resolves them: its
 * background and each text's fill, with the text.
 */
async function pictureColours() {
    return webview()
        .locator(".picture svg")
        .evaluate((svg) => {
            const style = (element) => svg.ownerDocument.defaultView.getComputedStyle(element);
            return {
                background: style(svg.querySelector(".srtr-background")).fill,
                texts: [...svg.querySelectorAll("text")].map((t) => ({ text: t.textContent, fill: style(t).fill })),
            };
        });
}

/**
 * Every text of the picture in front reads on its background: WCAG's 4.5:1
 * for the names and labels in the theme's foreground, 3:1 for the
 * coloured marks (trace, corrections). `dark` says which theme it is.
 */
async function assertReadable(dark, what) {
    const { background, texts } = await pictureColours();
    assert.equal(luminance(background) < 0.2, dark, `${what}: background ${background}`);
    assert.ok(texts.length > 0, what);
    const foreground = texts.map((t) => t.fill).sort((a, b) => texts.filter((t) => t.fill === b).length - texts.filter((t) => t.fill === a).length)[0];
    for (const { text, fill } of texts) {
        const ratio = contrast(fill, background);
        const needed = fill === foreground ? 4.5 : 3;
        assert.ok(ratio >= needed, `${what}: "${text}" in ${fill} on ${background}: contrast ${ratio.toFixed(2)} < ${needed}`);
    }
}

describe("VS Code with srtr: the state graph and the timeline", { timeout: 300_000 }, () => {
    before(async () => {
        ({ vscode, page, ui } = await launchWorkbench({
            sampleDir: sampleWithRun2(),
            artifactsName: "pictures",
            vsix: join(extensionRoot, "srtr.vsix"),
            settings: { ...serverSettings(), ...quietSettings },
        }));
    });

    after(async () => {
        await stopWorkbench(vscode, ui);
        if (copies) rmSync(copies, { recursive: true, force: true });
    });

    it("opens attacker.rsm and the server answers", async () => {
        await ui.openMachine();
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" }).waitFor({ timeout: 60_000 });
    });

    it("shows the state graph beside the machine, with the selected trace's path", async () => {
        // The selection starts at the correction, run1 t=5.
        await page.locator(".statusbar-item", { hasText: "run1:5 GOTO" }).waitFor();
        await ui.runCommand("SRTR: Show State Graph");
        await page.locator(".tab", { hasText: "State Graph: attacker.rsm" }).waitFor();
        const graph = webview();
        for (const name of ["START", "GOTO", "KICK", "END"]) {
            await graph.locator(`.picture g.srtr-state[data-state="${name}"]`).waitFor();
        }
        // run1 drawn over it: its steps counted on the states and edges, its correction dashed.
        await graph.locator(".caption", { hasText: /^Trace run1 drawn: / }).waitFor();
        const text = await graph.locator(".picture svg").textContent();
        assert.match(text, /GOTO8 visits/);
        assert.match(text, /otherwise ×7/);
        assert.match(text, /✗ t=5: expect KICK/);
        await graph.locator('.picture g.srtr-correction[data-t="5"][data-from="GOTO"][data-to="KICK"]').waitFor();
        // Scaled to the panel's width: give it the window for the picture.
        await page.locator(".tab", { hasText: "State Graph: attacker.rsm" }).click();
        await ui.runCommand("View: Toggle Maximize Editor Group");
        await ui.shot("graph");
        await ui.runCommand("View: Toggle Maximize Editor Group");
        await page.locator(".monaco-editor .view-lines", { hasText: "machine Attacker" }).waitFor();
    });

    it("goes to a state's declaration when it is clicked", async () => {
        await ui.goTo({ line: 20, column: 1 });
        // The label is drawn over the box: a person clicks the name, here
        // the first of its two lines ("GOTO", "8 visits").
        await webview().locator(".picture svg text tspan", { hasText: /^GOTO$/ }).click();
        // `states START, GOTO, KICK, END;` is line 3; GOTO is selected there.
        const goto = where(machine, "GOTO");
        assert.equal(goto.line, 3);
        await page.locator(".statusbar", { hasText: `Ln 3, Col ${goto.column + 4} (4 selected)` }).waitFor();
    });

    it("draws another trace's path once one of its timesteps is selected", async () => {
        await ui.runCommand("SRTR: Select Trace Timestep");
        await page.locator(".quick-input-widget input").fill("run2 t=1");
        await page.locator(".quick-input-widget .monaco-list-row", { hasText: "run2 t=1" }).first().click();
        await page.locator(".statusbar-item", { hasText: "run2:1 GOTO" }).waitFor();
        const graph = webview();
        await graph.locator(".caption", { hasText: /^Trace run2 drawn: / }).waitFor();
        const drawn = await graph.locator(".picture svg").textContent();
        assert.match(drawn, /GOTO2 visits/);
        assert.match(drawn, /otherwise ×1/);
        // run2 has no correction.
        assert.equal(await graph.locator(".picture g.srtr-correction").count(), 0);
        await ui.shot("graph-run2");
        // Back to the correction, for the timeline's tests.
        await ui.runCommand("SRTR: Select Trace Timestep");
        await page.locator(".quick-input-widget input").fill("run1 t=5");
        await page.locator(".quick-input-widget .monaco-list-row", { hasText: "run1 t=5" }).first().click();
        await page.locator(".statusbar-item", { hasText: "run1:5 GOTO" }).waitFor();
        await webview().locator(".caption", { hasText: /^Trace run1 drawn: / }).waitFor();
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

    it("reads in a dark and a light theme", async () => {
        for (const [dark, theme] of [
            [true, "Dark Modern"],
            [false, "Light Modern"],
        ]) {
            if (!dark) {
                await ui.runCommand("Preferences: Color Theme");
                await page.locator(".quick-input-widget input").fill(theme);
                await page.locator(".quick-input-widget .monaco-list-row", { hasText: `${theme}` }).first().click();
                await page.locator(".monaco-workbench.vs").waitFor();
            }
            const name = dark ? "dark" : "light";
            await page.locator(".tab", { hasText: "Timeline: attacker.rsm" }).click();
            await webview().locator('.picture g.srtr-step[data-t="5"]').waitFor();
            await assertReadable(dark, `the timeline, ${theme}`);
            await ui.shot(`timeline-${name}`);
            await page.locator(".tab", { hasText: "State Graph: attacker.rsm" }).click();
            await webview().locator('.picture g.srtr-state[data-state="GOTO"]').waitFor();
            await assertReadable(dark, `the state graph, ${theme}`);
            await ui.shot(`graph-${name}`);
        }
        await page.locator(".tab", { hasText: "Timeline: attacker.rsm" }).click();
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
