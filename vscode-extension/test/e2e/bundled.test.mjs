// The platform package in a real VS Code (code-server, headless Chromium):
// srtr-linux-x64.vsix installed with no `srtr` on PATH, no
// $SRTR_SERVER_PATH and no srtr.server.path setting, so the only server the
// extension can find is the one inside it (server/srtr). On a copy of
// samples/fig3: the lens over `transition` comes from that server, and the
// "SRTR Language Server" output says which binary it runs. The package is
// built first when it is missing or older than what goes into it
// (scripts/package-platform.mjs, with the binary of srtrBinary()).
// Screenshots go to target/e2e-artifacts/bundled/.

import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { existsSync, readdirSync, readFileSync, statSync } from "node:fs";
import { delimiter, join } from "node:path";
import { after, before, describe, it } from "node:test";

import { extensionRoot, launchWorkbench, quietSettings, repoRoot, srtrBinary, stopWorkbench } from "./harness.mjs";

const sample = join(repoRoot, "samples", "fig3");
const vsixPath = join(extensionRoot, "srtr-linux-x64.vsix");

/** srtr-linux-x64.vsix, packaged again unless it is newer than the binary and the built extension. */
function platformVsix() {
    const binary = srtrBinary();
    const inputs = [binary, join(extensionRoot, "dist", "extension.js"), join(extensionRoot, "package.json")];
    const newest = Math.max(...inputs.filter((p) => existsSync(p)).map((p) => statSync(p).mtimeMs));
    if (existsSync(vsixPath) && statSync(vsixPath).mtimeMs >= newest) return vsixPath;
    try {
        execFileSync(process.execPath, [join(extensionRoot, "scripts", "package-platform.mjs"), "linux-x64"], {
            cwd: extensionRoot,
            env: { ...process.env, SRTR_BIN: binary },
            stdio: ["ignore", "pipe", "pipe"],
            encoding: "utf8",
            timeout: 300_000,
        });
    } catch (error) {
        throw new Error(
            `could not package ${vsixPath} (run \`SRTR_BIN=${binary} npm run package:linux-x64\` in vscode-extension): ${error.stderr || error.message}`,
        );
    }
    assert.ok(existsSync(vsixPath), `scripts/package-platform.mjs wrote no ${vsixPath}`);
    return vsixPath;
}

/** This process's PATH without the folders that hold an `srtr`. */
function pathWithoutSrtr() {
    return (process.env.PATH ?? "")
        .split(delimiter)
        .filter((dir) => dir !== "" && !existsSync(join(dir, "srtr")))
        .join(delimiter);
}

/** The text of the "SRTR Language Server" output's log, once it has a line matching `pattern`. */
async function serverLog(userData, pattern, timeoutMs = 30_000) {
    const logs = join(userData, "logs");
    const deadline = Date.now() + timeoutMs;
    let text = "";
    while (Date.now() < deadline) {
        const log = existsSync(logs)
            ? readdirSync(logs, { recursive: true }).find((p) => String(p).endsWith("SRTR Language Server.log"))
            : undefined;
        if (log) {
            text = readFileSync(join(logs, String(log)), "utf8");
            if (pattern.test(text)) return text;
        }
        await new Promise((r) => setTimeout(r, 250));
    }
    throw new Error(`the SRTR Language Server log has no line matching ${pattern} after ${timeoutMs} ms:\n${text}`);
}

let vscode;
let page;
let ui;

describe("VS Code with the srtr bundled in the linux-x64 package", { timeout: 420_000 }, () => {
    before(async () => {
        const vsix = platformVsix();
        const path = pathWithoutSrtr();
        for (const dir of path.split(delimiter)) assert.ok(!existsSync(join(dir, "srtr")), `srtr is still on PATH in ${dir}`);
        // No srtr.server.path; launch passes no $SRTR_SERVER_PATH on.
        ({ vscode, page, ui } = await launchWorkbench({
            sampleDir: sample,
            vsix,
            settings: { ...quietSettings },
            env: { PATH: path },
            artifactsName: "bundled",
        }));
    });

    after(async () => {
        await stopWorkbench(vscode, ui);
    });

    it("opens attacker.rsm and the bundled server answers", async () => {
        await ui.openMachine();
        // The lens over `transition` is the server's: it is up and has the project.
        await page.locator(".codelens-decoration", { hasText: "run1 t=5: GOTO → GOTO, expected KICK ✗" }).waitFor({ timeout: 60_000 });
        await ui.shot("01-opened");
    });

    it("runs server/srtr from the installed linux-x64 extension", async () => {
        const text = await serverLog(vscode.userData, /^Using .* \(srtr \S+, from bundled\)$/m);
        const line = text.split("\n").find((l) => l.startsWith("Using "));
        // <extensions>/srtr.srtr-<version>/server/srtr
        const found = /^Using (\/\S+)\/(srtr\.srtr-[^/]+)\/server\/srtr \(srtr \S+, from bundled\)$/.exec(line);
        assert.ok(found, line);
        assert.doesNotMatch(text, /cannot start/);
        // The install kept the binary executable, and it is srtr.
        const [, extensions, folder] = found;
        const bundled = join(extensions, folder, "server", "srtr");
        assert.ok(statSync(bundled).mode & 0o100, `${bundled} is not executable`);
        assert.match(execFileSync(bundled, ["--version"], { encoding: "utf8" }), /^srtr \S+/);
        // The running server loaded the libz3 packaged beside it, not the
        // machine's: the package needs nothing installed.
        const pids = execFileSync("pgrep", ["-f", `${bundled} lsp`], { encoding: "utf8" }).trim().split("\n");
        const maps = pids.map((pid) => readFileSync(`/proc/${pid}/maps`, "utf8")).join("\n");
        assert.ok(maps.includes(join(extensions, folder, "server", "libz3.so.4")), `the server did not load server/libz3.so.4 (pids ${pids})`);
    });
});
