// Loads syntaxes/rsm.tmLanguage.json with vscode-textmate and the Oniguruma
// WebAssembly build, as VS Code does, and tokenizes whole texts.
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const vsctm = require("vscode-textmate");
const oniguruma = require("vscode-oniguruma");

const here = dirname(fileURLToPath(import.meta.url));
export const extensionRoot = join(here, "..", "..");
export const repoRoot = join(extensionRoot, "..");

let registry;

/** The RSM grammar, loaded once. */
export async function loadGrammar() {
    if (!registry) {
        const wasm = readFileSync(require.resolve("vscode-oniguruma/release/onig.wasm"));
        await oniguruma.loadWASM(wasm.buffer.slice(wasm.byteOffset, wasm.byteOffset + wasm.byteLength));
        registry = new vsctm.Registry({
            onigLib: Promise.resolve({
                createOnigScanner: (sources) => new oniguruma.OnigScanner(sources),
                createOnigString: (text) => new oniguruma.OnigString(text),
            }),
            loadGrammar: async (scopeName) => {
                if (scopeName !== "source.rsm") return null;
                const path = join(extensionRoot, "syntaxes", "rsm.tmLanguage.json");
                return vsctm.parseRawGrammar(readFileSync(path, "utf8"), path);
            },
        });
    }
    return registry.loadGrammar("source.rsm");
}

/**
 * Every token of `text`: `{ line, start, end, text, scopes }` with 0-based
 * lines and UTF-16 columns, the line's rule stack carried across lines.
 */
export function tokenize(grammar, text) {
    const tokens = [];
    let stack = vsctm.INITIAL;
    text.split(/\r?\n/).forEach((line, index) => {
        const result = grammar.tokenizeLine(line, stack);
        for (const token of result.tokens) {
            const end = Math.min(token.endIndex, line.length);
            if (end <= token.startIndex) continue;
            tokens.push({
                line: index,
                start: token.startIndex,
                end,
                text: line.slice(token.startIndex, end),
                scopes: token.scopes,
            });
        }
        stack = result.ruleStack;
    });
    return tokens;
}
