// Runs a real VS Code for the end-to-end test: code-server (installed by
// scripts/install-e2e.sh into a cache outside the repository) with the built
// .vsix installed and the real `srtr` binary as its server, and Debian's
// Chromium driven by playwright-core. Everything it writes (HOME, XDG_*,
// TMPDIR, the user data and extensions) is under one temp folder; code-server
// is stopped by its PID (its process group). No network but 127.0.0.1.

import { spawn, execFileSync } from "node:child_process";
import { cpSync, createWriteStream, existsSync, mkdirSync, mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { basename, dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const here = dirname(fileURLToPath(import.meta.url));
export const extensionRoot = join(here, "..", "..");
export const repoRoot = join(extensionRoot, "..");
export const artifacts = process.env.SRTR_E2E_ARTIFACTS ?? join(repoRoot, "target", "e2e-artifacts");

/** Fails with a message a person can act on. */
function need(condition, message) {
    if (!condition) throw new Error(message);
}

/** The srtr binary: $SRTR_BIN, else target/debug/srtr, else target/release/srtr. */
export function srtrBinary() {
    const candidates = [process.env.SRTR_BIN, join(repoRoot, "target", "debug", "srtr"), join(repoRoot, "target", "release", "srtr")];
    const found = candidates.find((p) => p && existsSync(p));
    need(found, "no srtr binary: run `cargo build` first (or set SRTR_BIN)");
    return found;
}

/** code-server's entry script: $SRTR_CODE_SERVER, else what scripts/install-e2e.sh installs. */
export function codeServerEntry() {
    if (process.env.SRTR_CODE_SERVER) return process.env.SRTR_CODE_SERVER;
    const out = execFileSync(join(extensionRoot, "scripts", "install-e2e.sh"), { encoding: "utf8", stdio: ["ignore", "pipe", "inherit"], timeout: 600_000 });
    return out.trim().split("\n").at(-1);
}

function freePort() {
    return new Promise((resolve, reject) => {
        const server = createServer();
        server.once("error", reject);
        server.listen(0, "127.0.0.1", () => {
            const { port } = server.address();
            server.close(() => resolve(port));
        });
    });
}

async function waitFor(what, check, timeoutMs) {
    const deadline = Date.now() + timeoutMs;
    let last;
    while (Date.now() < deadline) {
        try {
            if (await check()) return;
        } catch (error) {
            last = error;
        }
        await new Promise((r) => setTimeout(r, 200));
    }
    throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}${last ? `: ${last.message}` : ""}`);
}

/**
 * Starts code-server on a copy of `sampleDir` (a folder named as the
 * sample's) with the extension installed (and the extensions of
 * `otherVsix`, for the extension to meet) and `settings` as the user's
 * settings. Screenshots and logs go to `artifacts/<artifactsName>/` (the
 * sample's name unless given). `env` is added to the environment of
 * code-server, its extension host and Chromium (`PATH` is this process's
 * unless `env` gives one). Returns { url, workspace, userData, artifacts,
 * page, stop }.
 */
export async function launch({ sampleDir, settings, vsix, otherVsix = [], env: extraEnv = {}, artifactsName }) {
    const name = basename(sampleDir);
    const shots = join(artifacts, artifactsName ?? name);
    need(existsSync(vsix), `no ${vsix}: run \`npm run package\` in vscode-extension first`);
    for (const other of otherVsix) need(existsSync(other), `no ${other}`);
    // The installer also installs Chromium: run it before checking for either.
    const entry = codeServerEntry();
    need(entry && existsSync(entry), `code-server is not installed (${entry}): run vscode-extension/scripts/install-e2e.sh`);
    need(existsSync("/usr/bin/chromium"), "no /usr/bin/chromium: run vscode-extension/scripts/install-e2e.sh (apt-get install chromium)");

    const root = mkdtempSync(join(tmpdir(), "srtr-e2e-"));
    const dirs = {
        home: join(root, "home"),
        config: join(root, "config"),
        data: join(root, "data"),
        cache: join(root, "cache"),
        tmp: join(root, "tmp"),
        userData: join(root, "user-data"),
        extensions: join(root, "extensions"),
        workspace: join(root, name),
    };
    for (const dir of Object.values(dirs)) mkdirSync(dir, { recursive: true });
    cpSync(sampleDir, dirs.workspace, { recursive: true });
    mkdirSync(join(dirs.userData, "User"), { recursive: true });
    writeFileSync(join(dirs.userData, "User", "settings.json"), JSON.stringify(settings, null, 2));

    const env = {
        PATH: process.env.PATH,
        HOME: dirs.home,
        XDG_CONFIG_HOME: dirs.config,
        XDG_DATA_HOME: dirs.data,
        XDG_CACHE_HOME: dirs.cache,
        XDG_RUNTIME_DIR: dirs.tmp,
        TMPDIR: dirs.tmp,
        LANG: "C.UTF-8",
        RUST_BACKTRACE: "1",
        ...extraEnv,
    };
    const common = ["--user-data-dir", dirs.userData, "--extensions-dir", dirs.extensions];
    const installs = [vsix, ...otherVsix].flatMap((file) => ["--install-extension", file]);
    execFileSync(process.execPath, [entry, ...common, ...installs], { env, stdio: "pipe", timeout: 120_000 });

    rmSync(shots, { recursive: true, force: true });
    mkdirSync(shots, { recursive: true });
    const log = createWriteStream(join(shots, "code-server.log"));
    const port = await freePort();
    const server = spawn(
        process.execPath,
        [
            entry,
            "--bind-addr", `127.0.0.1:${port}`,
            "--auth", "none",
            "--disable-telemetry",
            "--disable-update-check",
            "--disable-workspace-trust",
            "--disable-getting-started-override",
            ...common,
            dirs.workspace,
        ],
        { env, detached: true, stdio: ["ignore", "pipe", "pipe"] },
    );
    server.stdout.pipe(log);
    server.stderr.pipe(log);
    const url = `http://127.0.0.1:${port}`;
    let browser;
    const stop = async () => {
        await browser?.close().catch(() => undefined);
        if (server.exitCode === null) {
            try {
                process.kill(-server.pid, "SIGTERM");
            } catch {
                // already gone
            }
            const exited = await Promise.race([
                new Promise((r) => server.once("exit", () => r(true))),
                new Promise((r) => setTimeout(() => r(false), 5_000)),
            ]);
            if (!exited) {
                try {
                    process.kill(-server.pid, "SIGKILL");
                } catch {
                    // already gone
                }
            }
        }
        log.end();
        // The extension host's logs, with the "SRTR Language Server" output.
        const logs = join(dirs.userData, "logs");
        if (existsSync(logs)) cpSync(logs, join(shots, "logs"), { recursive: true });
        rmSync(root, { recursive: true, force: true, maxRetries: 3 });
    };
    try {
        await waitFor("code-server to answer", async () => (await fetch(`${url}/healthz`)).ok, 60_000);
        browser = await chromium.launch({
            executablePath: "/usr/bin/chromium",
            headless: true,
            env: { ...env, HOME: dirs.home },
            timeout: 60_000,
            args: [
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--disable-dev-shm-usage",
            ],
        });
        const context = await browser.newContext({ viewport: { width: 1280, height: 820 }, deviceScaleFactor: 1 });
        const page = await context.newPage();
        page.setDefaultTimeout(30_000);
        await page.goto(`${url}/?folder=${encodeURIComponent(dirs.workspace)}`, { timeout: 60_000 });
        return { url, workspace: dirs.workspace, userData: dirs.userData, artifacts: shots, page, stop };
    } catch (error) {
        await stop();
        throw error;
    }
}

/** User settings that keep the workbench quiet and the same on every run. */
export const quietSettings = {
    "workbench.colorTheme": "Default Dark Modern",
    "workbench.startupEditor": "none",
    "workbench.tips.enabled": false,
    "workbench.enableExperiments": false,
    "extensions.autoCheckUpdates": false,
    "extensions.autoUpdate": false,
    "extensions.ignoreRecommendations": true,
    "telemetry.telemetryLevel": "off",
    "update.mode": "none",
    "files.autoSave": "off",
    "editor.minimap.enabled": false,
    "editor.hover.delay": 200,
    "chat.commandCenter.enabled": false,
    "window.commandCenter": false,
};

/**
 * What a person does in the workbench of `vscode` (from `launch`): take
 * screenshots, move the cursor, run commands from the palette.
 */
export function workbench(vscode) {
    const { page } = vscode;
    const ui = {
        /** A screenshot of the page, or of `locator`, as `<name>.png`. */
        async shot(name, locator) {
            const path = join(vscode.artifacts, `${name}.png`);
            if (locator) await locator.screenshot({ path });
            else await page.screenshot({ path });
        },
        /** The editor area (for pictures of the code alone). */
        editorPart() {
            return page.locator(".part.editor");
        },
        async closeWidgets() {
            for (let i = 0; i < 3; i++) await page.keyboard.press("Escape");
        },
        /** Puts the cursor at a line and column through "Go to Line/Column" (Ctrl+G). */
        async goTo({ line, column }) {
            await page.locator(".monaco-editor .view-lines").first().click();
            await page.keyboard.press("Control+G");
            const input = page.locator(".quick-input-widget input");
            await input.waitFor({ state: "visible" });
            await input.fill(`:${line}:${column}`);
            await page.keyboard.press("Enter");
            await page.locator(".quick-input-widget").waitFor({ state: "hidden" });
            await page.locator(".statusbar", { hasText: `Ln ${line}, Col ${column}` }).waitFor();
        },
        /** Runs a command from the palette (F1) by its title. */
        async runCommand(title) {
            const input = page.locator(".quick-input-widget input");
            for (let attempt = 1; ; attempt++) {
                await page.keyboard.press("F1");
                try {
                    await input.waitFor({ state: "visible", timeout: 10_000 });
                    await input.fill(`>${title}`, { timeout: 5_000 });
                    break;
                } catch (error) {
                    // The palette closes as it opens when the focus is
                    // still moving into a webview: open it again.
                    if (attempt === 3) throw error;
                    await page.keyboard.press("Escape");
                }
            }
            const row = page.locator(".quick-input-widget .monaco-list-row", { hasText: title }).first();
            await row.waitFor({ state: "visible" });
            await row.click();
        },
        /** Opens `attacker.rsm` from the explorer and waits for its text. */
        async openMachine() {
            await page.locator(".explorer-folders-view .monaco-list-row", { hasText: "attacker.rsm" }).click();
            await page.locator(".monaco-editor .view-lines", { hasText: "machine Attacker" }).waitFor();
        },
        /** Opens the code actions at the cursor (Ctrl+.) and applies the one titled `title`. */
        async applyCodeAction(title, beforeApplying) {
            await page.keyboard.press("Control+.");
            const action = page.locator(".action-widget .monaco-list-row", { hasText: title });
            await action.waitFor();
            if (beforeApplying) await beforeApplying();
            // The widget takes the keyboard (a pointer block covers it): move
            // the focus to the action and press Enter, as a person would.
            for (let i = 0; i < 10 && !(await action.evaluate((e) => e.classList.contains("focused"))); i++) {
                await page.keyboard.press("ArrowDown");
            }
            await page.keyboard.press("Enter");
        },
    };
    return ui;
}

/** The settings that point the extension at the `srtr` under test, logging its traffic. */
export function serverSettings() {
    return { "srtr.server.path": srtrBinary(), "srtr.trace.server": "verbose" };
}

/**
 * `launch(options)`, then its workbench loaded: `{ vscode, page, ui }`.
 * `stopWorkbench` takes the last screenshot and stops it.
 */
export async function launchWorkbench(options) {
    const vscode = await launch(options);
    const ui = workbench(vscode);
    try {
        await vscode.page.locator(".monaco-workbench").waitFor({ timeout: 60_000 });
    } catch (error) {
        // Nothing is returned for the suite's `after` to stop.
        await stopWorkbench(vscode, ui);
        throw error;
    }
    return { vscode, page: vscode.page, ui };
}

/** The end of a suite: a last screenshot, if there is a page, then VS Code stopped. */
export async function stopWorkbench(vscode, ui) {
    if (vscode?.page && ui) await ui.shot("zz-last").catch(() => undefined);
    await vscode?.stop();
}

/** The 1-based line and column of `needle` (its `occurrence`th) in `text`. */
export function where(text, needle, occurrence = 0) {
    const lines = text.split("\n");
    let seen = 0;
    for (let i = 0; i < lines.length; i++) {
        let column = lines[i].indexOf(needle);
        while (column >= 0) {
            if (seen++ === occurrence) return { line: i + 1, column: column + 1 };
            column = lines[i].indexOf(needle, column + 1);
        }
    }
    throw new Error(`${needle} is not in the text`);
}
