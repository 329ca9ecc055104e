// Builds the extension into one file, dist/extension.js, with `vscode` left
// to the host; `--tests` instead bundles each unit test with the pure
// modules it imports into out/test/, for `node --test` (no vscode there, so a
// pure module that imports it fails its tests).
import * as esbuild from "esbuild";
import { readdirSync } from "node:fs";

const args = new Set(process.argv.slice(2));
const production = args.has("--production");

if (args.has("--tests")) {
    const entryPoints = readdirSync("test/unit")
        .filter((f) => f.endsWith(".test.ts"))
        .map((f) => `test/unit/${f}`);
    await esbuild.build({
        entryPoints,
        outdir: "out/test",
        bundle: true,
        platform: "node",
        format: "cjs",
        target: "node20",
        sourcemap: "inline",
        logLevel: "warning",
    });
} else {
    const options = {
        entryPoints: ["src/main.ts"],
        outfile: "dist/extension.js",
        bundle: true,
        external: ["vscode"],
        platform: "node",
        format: "cjs",
        target: "node18",
        minify: production,
        sourcemap: !production,
        logLevel: "warning",
    };
    if (args.has("--watch")) {
        const context = await esbuild.context(options);
        await context.watch();
    } else {
        await esbuild.build(options);
    }
}
