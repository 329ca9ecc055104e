// Packages the extension for one platform with the `srtr` binary inside, at
// server/srtr, where src/server_path.ts looks for a bundled server:
// `npm run package:linux-x64` writes srtr-linux-x64.vsix. The binary is
// $SRTR_BIN, else ../target/release/srtr, else ../target/debug/srtr; it must be
// an x86-64 ELF that answers `--version` as srtr. The plain `npm run package`
// (srtr.vsix, no binary) is left as it is: .vscodeignore keeps server/ out,
// and vsce gets a copy of it here that lets server/srtr in. server/ is only a
// staging folder, removed afterwards, so a stale binary never shadows the one
// on PATH when the extension runs from source. It builds no Rust.
//
// The shared libraries the binary needs beyond the C and C++ runtimes (libz3)
// go beside it in server/. A release binary (scripts/release) finds them there
// through its run path `$ORIGIN`; `--self-contained` insists on that, failing
// when any of them would resolve elsewhere without LD_LIBRARY_PATH. Without
// it a debug build linked to the system's libz3 is also accepted, and the
// extension's LD_LIBRARY_PATH (src/server_path.ts, `bundledEnv`) finds the
// copy.
//
// Usage: node scripts/package-platform.mjs [TARGET] [--self-contained] [--out FILE]
//        (TARGET: linux-x64; FILE defaults to srtr-TARGET.vsix here)

import { execFileSync } from "node:child_process";
import { chmodSync, copyFileSync, existsSync, mkdirSync, mkdtempSync, openSync, readFileSync, readSync, realpathSync, closeSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

const extensionRoot = join(dirname(fileURLToPath(import.meta.url)), "..");
const repoRoot = join(extensionRoot, "..");

/** What each supported target bundles: the binary's name and its ELF machine. */
const TARGETS = {
    "linux-x64": { executable: "srtr", elfMachine: 0x3e, host: "linux-x64" },
};

function fail(message) {
    console.error(`package-platform: ${message}`);
    process.exit(2);
}

/** $SRTR_BIN, else the release build, else the debug build. */
function binaryPath() {
    if (process.env.SRTR_BIN) {
        const given = resolve(process.env.SRTR_BIN);
        if (!existsSync(given)) fail(`SRTR_BIN is ${given}, which does not exist`);
        return given;
    }
    const builds = ["release", "debug"].map((profile) => join(repoRoot, "target", profile, "srtr"));
    const found = builds.find((p) => existsSync(p));
    if (!found) fail(`no srtr binary at ${builds.join(" or ")}: run \`cargo build --release\` first, or set SRTR_BIN`);
    return found;
}

/** Fails unless `file` is a 64-bit little-endian ELF for `machine`. */
function checkElf(file, machine) {
    const header = Buffer.alloc(20);
    const fd = openSync(file, "r");
    try {
        readSync(fd, header, 0, header.length, 0);
    } finally {
        closeSync(fd);
    }
    const isElf = header.subarray(0, 4).equals(Buffer.from([0x7f, 0x45, 0x4c, 0x46]));
    if (!isElf || header[4] !== 2 || header[5] !== 1 || header.readUInt16LE(18) !== machine) {
        fail(`${file} is not a 64-bit little-endian ELF executable for machine 0x${machine.toString(16)}`);
    }
}

/**
 * The libraries `file` needs beyond the C and C++ runtimes (libz3, when it
 * links Z3 dynamically), as `{ name, path }` from `ldd`, resolved with
 * `env`.
 */
function extraLibraries(file, env = process.env) {
    let out;
    try {
        out = execFileSync("ldd", [file], { encoding: "utf8", env, stdio: ["ignore", "pipe", "ignore"] });
    } catch {
        return [];
    }
    const runtime = /^(linux-vdso|ld-linux[\w-]*|libc|libm|libdl|libpthread|librt|libgcc_s|libstdc\+\+)\.so/;
    return out
        .split("\n")
        .map((line) => {
            const [name, arrow, path] = line.trim().split(/\s+/);
            return { name, path: arrow === "=>" ? path : undefined };
        })
        .filter(({ name }) => name && !name.startsWith("/") && !runtime.test(name));
}

/** TARGET, --self-contained and --out FILE, in any order. */
function parseArguments(args) {
    const parsed = { target: "linux-x64", selfContained: false, out: undefined };
    for (let i = 0; i < args.length; i++) {
        if (args[i] === "--self-contained") parsed.selfContained = true;
        else if (args[i] === "--out" && i + 1 < args.length) parsed.out = resolve(args[++i]);
        else if (!args[i].startsWith("--")) parsed.target = args[i];
        else fail(`unknown argument ${args[i]} (usage: package-platform.mjs [TARGET] [--self-contained] [--out FILE])`);
    }
    return parsed;
}

const { target, selfContained, out: outArgument } = parseArguments(process.argv.slice(2));
const spec = TARGETS[target];
if (!spec) fail(`unsupported target ${target}; supported: ${Object.keys(TARGETS).join(", ")}`);

const binary = binaryPath();
checkElf(binary, spec.elfMachine);
if (`${process.platform}-${process.arch}` === spec.host) {
    let version = "";
    try {
        version = execFileSync(binary, ["--version"], { encoding: "utf8", timeout: 30_000 }).trim();
    } catch (error) {
        fail(`${binary} --version failed: ${error.message}`);
    }
    if (!/^srtr \S+/.test(version)) fail(`${binary} --version printed ${JSON.stringify(version)}, not \`srtr <version>\``);
    console.log(`package-platform: bundling ${binary} (${version}) for ${target}`);
} else {
    console.log(`package-platform: bundling ${binary} for ${target} (not run: this host is ${process.platform}-${process.arch})`);
}
// The shared libraries it needs beyond the C and C++ runtimes go beside it
// in server/; the extension starts a bundled server with server/ on
// LD_LIBRARY_PATH (src/server_path.ts, `bundledEnv`).
const libraries = extraLibraries(binary);
const missing = libraries.filter((l) => !l.path || !existsSync(l.path));
if (missing.length > 0) fail(`the binary needs ${missing.map((l) => l.name).join(", ")}, which this machine lacks`);

const serverDir = join(extensionRoot, "server");
const staging = mkdtempSync(join(tmpdir(), "srtr-vsix-"));
const out = outArgument ?? join(extensionRoot, `srtr-${target}.vsix`);
try {
    rmSync(serverDir, { recursive: true, force: true });
    mkdirSync(serverDir);
    const bundled = join(serverDir, spec.executable);
    copyFileSync(binary, bundled);
    chmodSync(bundled, 0o755);
    for (const library of libraries) {
        copyFileSync(library.path, join(serverDir, library.name));
        console.log(`package-platform: bundling ${library.path} as server/${library.name}`);
    }
    // With server/ on the library path, each of them resolves there.
    const resolved = extraLibraries(bundled, { ...process.env, LD_LIBRARY_PATH: serverDir });
    const elsewhere = resolved.filter((l) => !l.path || dirname(l.path) !== serverDir);
    if (elsewhere.length > 0) fail(`with server/ on LD_LIBRARY_PATH, ${elsewhere.map((l) => `${l.name} => ${l.path}`).join(", ")} still resolves elsewhere`);
    if (selfContained) {
        // As a user's machine starts it: no LD_LIBRARY_PATH, so only the
        // binary's run path can find server/.
        const withoutPath = { ...process.env };
        delete withoutPath.LD_LIBRARY_PATH;
        const alone = extraLibraries(bundled, withoutPath);
        const outside = alone.filter((l) => !l.path || !existsSync(l.path) || dirname(realpathSync(l.path)) !== realpathSync(serverDir));
        if (outside.length > 0) fail(`--self-contained: without LD_LIBRARY_PATH, ${outside.map((l) => `${l.name} => ${l.path ?? "not found"}`).join(", ")} resolves outside server/ (is the binary's run path $ORIGIN?)`);
        console.log(`package-platform: ${alone.map((l) => l.name).join(", ") || "no extra library"} found in server/ through the binary's run path`);
    }

    // .vscodeignore plus the files the platform package adds.
    const ignoreFile = join(staging, "vscodeignore");
    const ignore = readFileSync(join(extensionRoot, ".vscodeignore"), "utf8");
    const added = [spec.executable, ...libraries.map((l) => l.name)].map((f) => `!server/${f}`).join("\n");
    writeFileSync(ignoreFile, `${ignore.trimEnd()}\n${added}\n`);

    const run = (file, args) => execFileSync(file, args, { cwd: extensionRoot, stdio: "inherit" });
    run(process.execPath, ["esbuild.mjs", "--production"]);
    run(join(extensionRoot, "node_modules", ".bin", "vsce"), [
        "package",
        "--no-dependencies",
        "--target", target,
        "--ignoreFile", ignoreFile,
        "--out", out,
    ]);
} finally {
    rmSync(serverDir, { recursive: true, force: true });
    rmSync(staging, { recursive: true, force: true });
}
console.log(`package-platform: wrote ${out}`);
