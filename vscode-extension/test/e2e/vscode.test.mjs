// The extension in a real VS Code (code-server 4.100.3 = VS Code 1.100.3, in
// headless Chromium) with the real `srtr lsp`, on a copy of samples/fig3, used
// as a person would: open attacker.rsm from the explorer, look at the
// parameters' styles with "Inspect Editor Tokens and Scopes", hover the
// transition, apply the repair code action and save, pick a timestep from the
// palette, type an error. Beside it a stand-in for Even Better TOML (which
// cannot be installed here: no Open VSX), whose settings the extension fills
// with srtr.toml's schema, checked with taplo, Even Better TOML's engine.
// Screenshots go to target/e2e-artifacts/fig3/.

import assert from "node:assert/strict";
import { execFileSync, spawnSync } from "node:child_process";
import { mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { after, before, describe, it } from "node:test";
import { fileURLToPath } from "node:url";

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
/** The folder of the Even Better TOML stand-in and its package. */
let standIn;

/** The key srtr maps in `evenBetterToml.schema.associations`. */
const ASSOCIATION_KEY = "(^|/)srtr\\.toml$";
/** What the user had there before: it stays as it is. */
const USERS_ASSOCIATIONS = { "(^|/)Cargo\\.toml$": "https://json.schemastore.org/cargo.json" };

/**
 * Packages an extension that is Even Better TOML to VS Code: its id
 * (tamasfe.even-better-toml) and the one setting srtr writes, which VS Code
 * refuses to write unless an extension declares it. No code: srtr looks only
 * at whether it is installed. Returns the `.vsix`.
 */
function packageEvenBetterTomlStandIn(dir) {
    const manifest = {
        name: "even-better-toml",
        publisher: "tamasfe",
        displayName: "Even Better TOML (stand-in for srtr's test)",
        description: "Declares evenBetterToml.schema.associations, as Even Better TOML does",
        version: "0.0.1",
        engines: { vscode: "^1.82.0" },
        contributes: {
            configuration: {
                title: "Even Better TOML",
                properties: {
                    "evenBetterToml.schema.associations": {
                        type: "object",
                        additionalProperties: { type: "string" },
                        default: {},
                        description: "Regexes matched against a document's URI, each with the URL of a schema",
                    },
                },
            },
        },
    };
    writeFileSync(join(dir, "package.json"), JSON.stringify(manifest, null, 2));
    writeFileSync(join(dir, "README.md"), "# Even Better TOML stand-in\n\nsrtr's end-to-end test installs this in place of tamasfe.even-better-toml.\n");
    const vsce = join(extensionRoot, "node_modules", "@vscode", "vsce", "vsce");
    const out = join(dir, "even-better-toml.vsix");
    execFileSync(process.execPath, [vsce, "package", "--allow-missing-repository", "--skip-license", "--out", out], { cwd: dir, stdio: "pipe", timeout: 120_000 });
    return out;
}

/** The user's settings.json of the running VS Code. */
function userSettings() {
    return JSON.parse(readFileSync(join(vscode.userData, "User", "settings.json"), "utf8"));
}

/** Waits until the user's settings satisfy `check` (VS Code writes them a moment after the event). */
async function settingsWhere(what, check) {
    const deadline = Date.now() + 30_000;
    for (;;) {
        const settings = userSettings();
        if (check(settings)) return settings;
        if (Date.now() > deadline) throw new Error(`the user settings never had ${what}: ${JSON.stringify(settings)}`);
        await new Promise((r) => setTimeout(r, 250));
    }
}

/** `taplo check` (@taplo/cli, Even Better TOML's engine) of `file` against the schema at `schemaUri`. */
function taploCheck(schemaUri, file) {
    const cli = join(extensionRoot, "node_modules", "@taplo", "cli");
    const bin = JSON.parse(readFileSync(join(cli, "package.json"), "utf8")).bin.taplo;
    const args = [join(cli, bin), "check", "--no-auto-config", "--colors", "never", "--schema", schemaUri, file];
    const run = spawnSync(process.execPath, args, { encoding: "utf8", timeout: 60_000 });
    return { status: run.status, output: `${run.stdout}${run.stderr}` };
}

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
        standIn = mkdtempSync(join(tmpdir(), "srtr-even-better-toml-"));
        vscode = await launch({
            sampleDir: sample,
            vsix: join(extensionRoot, "srtr.vsix"),
            otherVsix: [packageEvenBetterTomlStandIn(standIn)],
            settings: {
                "srtr.server.path": srtrBinary(),
                "srtr.trace.server": "verbose",
                // Sent to the server; samples/fig3's [repair] table wins over them.
                "srtr.repair.penalty": 2,
                "srtr.repair.cost": "relative",
                "srtr.repair.timeoutMs": 5000,
                "evenBetterToml.schema.associations": USERS_ASSOCIATIONS,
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
        if (standIn) rmSync(standIn, { recursive: true, force: true });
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

    it("gives Even Better TOML srtr.toml's schema, which taplo checks the project against", async () => {
        const settings = await settingsWhere(`evenBetterToml.schema.associations["${ASSOCIATION_KEY}"]`, (s) =>
            Boolean(s["evenBetterToml.schema.associations"]?.[ASSOCIATION_KEY]),
        );
        const { [ASSOCIATION_KEY]: uri, ...others } = settings["evenBetterToml.schema.associations"];
        assert.deepEqual(others, USERS_ASSOCIATIONS);
        assert.match(uri, /^file:\/\//);
        // A copy in the extension's global storage, byte for byte the schema it ships.
        const copy = fileURLToPath(uri);
        assert.ok(copy.startsWith(join(vscode.userData, "User", "globalStorage")), copy);
        assert.ok(readFileSync(copy).equals(readFileSync(join(extensionRoot, "schemas", "srtr.toml.schema.json"))), `${copy} is not the schema`);
        // The project passes it; a broken copy fails it, and taplo says why.
        const project = join(vscode.workspace, "srtr.toml");
        const good = taploCheck(uri, project);
        assert.equal(good.status, 0, good.output);
        const broken = join(standIn, "srtr.toml");
        const text = readFileSync(project, "utf8");
        assert.match(text, /^penalty = 1\.0 /m);
        writeFileSync(broken, text.replace(/^penalty = .*$/m, 'penalty = "high"'));
        const bad = taploCheck(uri, broken);
        assert.notEqual(bad.status, 0, bad.output);
        assert.match(bad.output, /error: "high" is not of type "number"/, bad.output);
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

    it("takes the schema away from Even Better TOML when srtr.tomlSchema.associate is turned off", async () => {
        await runCommand("Preferences: Open Settings (UI)");
        await page.locator(".settings-editor").waitFor();
        // The search box has the focus.
        await page.keyboard.type("srtr.tomlSchema.associate");
        const setting = page.locator(".settings-editor .setting-item-bool", { hasText: "Even Better TOML" });
        const checkbox = setting.locator(".setting-value-checkbox");
        await checkbox.waitFor();
        assert.equal(await checkbox.getAttribute("aria-checked"), "true");
        await shot("14-toml-schema-setting");
        await checkbox.click();
        const now = await settingsWhere(`no ${ASSOCIATION_KEY}`, (s) => !(ASSOCIATION_KEY in (s["evenBetterToml.schema.associations"] ?? {})));
        assert.equal(now["srtr.tomlSchema.associate"], false);
        // The user's own mapping stays.
        assert.deepEqual(now["evenBetterToml.schema.associations"], USERS_ASSOCIATIONS);
    });
});
