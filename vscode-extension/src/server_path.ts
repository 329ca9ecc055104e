// Finding the `srtr` binary that runs the language server: the candidates in
// order — $SRTR_SERVER_PATH, the `srtr.server.path` setting, a binary bundled
// in the extension (server/srtr), then `srtr` on PATH — each checked by running
// `<path> --version`, the first that answers wins. Pure: the file system and
// the process runner are passed in, so the tests need neither VS Code nor a
// binary. It does not download anything.

import { execFile } from "node:child_process";
import * as path from "node:path";

export type Source = "env" | "setting" | "bundled" | "PATH";

export interface Candidate {
    path: string;
    source: Source;
}

/** What the discovery looks at, all injected. */
export interface Environment {
    /** `process.env`. */
    env: Record<string, string | undefined>;
    /** The `srtr.server.path` setting, if set. */
    setting: string | null | undefined;
    /** The extension's folder. */
    extensionPath: string;
    platform: NodeJS.Platform;
    homedir: string;
    /** Whether `p` is a file (executable or not: `--version` decides). */
    isFile: (p: string) => boolean;
}

/** The answer of `<path> --version`. */
export type Probe = { ok: true; version: string } | { ok: false; error: string };

export interface Found {
    candidate: Candidate;
    version: string;
    /** Explicit candidates (env, setting) that were tried first and failed. */
    skipped: Tried[];
}

export interface Tried {
    candidate: Candidate;
    error: string;
}

export const ENV_VAR = "SRTR_SERVER_PATH";

function expandHome(p: string, homedir: string): string {
    if (p === "~") return homedir;
    if (p.startsWith("~/")) return path.join(homedir, p.slice(2));
    return p;
}

function executableName(platform: NodeJS.Platform): string {
    return platform === "win32" ? "srtr.exe" : "srtr";
}

/** The candidates, in the order they are tried. */
export function candidates(environment: Environment): Candidate[] {
    const found: Candidate[] = [];
    const fromEnv = environment.env[ENV_VAR]?.trim();
    if (fromEnv) found.push({ path: expandHome(fromEnv, environment.homedir), source: "env" });
    const setting = environment.setting?.trim();
    if (setting) found.push({ path: expandHome(setting, environment.homedir), source: "setting" });
    const name = executableName(environment.platform);
    const bundled = path.join(environment.extensionPath, "server", name);
    if (environment.isFile(bundled)) found.push({ path: bundled, source: "bundled" });
    const separator = environment.platform === "win32" ? ";" : ":";
    const pathVar = environment.env["PATH"] ?? environment.env["Path"] ?? "";
    for (const dir of pathVar.split(separator)) {
        if (dir === "") continue;
        const onPath = path.join(dir, name);
        if (environment.isFile(onPath)) {
            found.push({ path: onPath, source: "PATH" });
            break;
        }
    }
    return found;
}

/** Whether `--version`'s output is that of srtr (`srtr 0.1.0`). */
export function parseVersion(stdout: string): string | undefined {
    const line = stdout.trim().split("\n")[0]?.trim() ?? "";
    return /^srtr \S+/.test(line) ? line : undefined;
}

/** Runs `<file> --version` (at most `timeoutMs`) and checks it is srtr. */
/**
 * The environment to run `file` in: a server bundled in `extensionPath`'s
 * server/ finds the shared libraries packaged beside it (libz3), so that
 * the platform .vsix needs nothing installed; any other runs in `env`.
 */
export function bundledEnv(
    file: string,
    extensionPath: string,
    env: Record<string, string | undefined>,
): Record<string, string | undefined> {
    const serverDir = path.join(extensionPath, "server");
    if (path.dirname(file) !== serverDir) return env;
    const existing = env["LD_LIBRARY_PATH"];
    return { ...env, LD_LIBRARY_PATH: existing ? `${serverDir}${path.delimiter}${existing}` : serverDir };
}

export function runVersion(
    file: string,
    timeoutMs = 10_000,
    env: Record<string, string | undefined> = process.env,
): Promise<Probe> {
    return new Promise((resolve) => {
        execFile(file, ["--version"], { timeout: timeoutMs, windowsHide: true, env }, (error, stdout, stderr) => {
            if (error) {
                const reason =
                    (error as NodeJS.ErrnoException).code === "ENOENT"
                        ? "no such file"
                        : (error as NodeJS.ErrnoException).code === "EACCES"
                          ? "not executable"
                          : error.killed
                            ? `\`--version\` did not answer within ${timeoutMs} ms`
                            : `\`--version\` failed: ${(stderr || error.message).trim()}`;
                resolve({ ok: false, error: reason });
                return;
            }
            const version = parseVersion(stdout);
            resolve(
                version
                    ? { ok: true, version }
                    : { ok: false, error: `\`--version\` printed ${JSON.stringify(stdout.trim())}, not \`srtr <version>\`` },
            );
        });
    });
}

/** Tries each candidate with `probe`; the first that works, or every failure. */
export async function findServer(
    list: Candidate[],
    probe: (p: string) => Promise<Probe>,
): Promise<Found | { tried: Tried[] }> {
    const tried: Tried[] = [];
    for (const candidate of list) {
        const answer = await probe(candidate.path);
        if (answer.ok) return { candidate, version: answer.version, skipped: tried };
        tried.push({ candidate, error: answer.error });
    }
    return { tried };
}

const WHERE: Record<Source, string> = {
    env: `$${ENV_VAR}`,
    setting: "the setting srtr.server.path",
    bundled: "the binary bundled with the extension",
    PATH: "PATH",
};

/** One failed candidate, for a message. */
export function describeTried(tried: Tried): string {
    return `${tried.candidate.path} (from ${WHERE[tried.candidate.source]}): ${tried.error}`;
}

/** The message when no candidate works: what was tried and what to do. */
export function notFoundMessage(tried: Tried[]): string {
    const what =
        tried.length === 0
            ? "no `srtr` binary was found: $SRTR_SERVER_PATH and the setting srtr.server.path are unset and `srtr` is not on PATH."
            : `no working \`srtr\` binary was found; tried ${tried.map(describeTried).join("; ")}.`;
    return (
        `SRTR: the language server cannot start: ${what} ` +
        "Install it (`cargo install --path .` in the srtr repository puts `srtr` on PATH) " +
        "or set srtr.server.path to the binary."
    );
}

/** A warning when an explicit path failed but a later candidate worked. */
export function skippedMessage(found: Found): string | undefined {
    if (found.skipped.length === 0) return undefined;
    return (
        `SRTR: ${found.skipped.map(describeTried).join("; ")}; ` +
        `using ${found.candidate.path} (from ${WHERE[found.candidate.source]}) instead.`
    );
}
