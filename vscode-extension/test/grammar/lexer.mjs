// An independent reference lexer for RSM (SPEC §1, lexical part), used to say
// what scope each piece of a sample should have. It knows the few contexts a
// TextMate grammar can see too — the names of `states`/`start`/`final`, a type
// after `:`, a built-in before `(` — and nothing of the language server's
// resolution, so it checks the grammar against the spec, not against itself.

export const KEYWORDS = new Set([
    "machine", "states", "start", "final", "input", "var", "param",
    "transition", "let", "if", "else", "return", "in",
]);
export const TYPES = new Set(["num", "bool", "vec2"]);
export const BUILTINS = new Set([
    "abs", "min", "max", "clamp", "dot", "cross", "vec2", "sqrt", "exp", "ln",
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "norm", "dist",
    "angle_mod", "floor", "ceil",
]);

const OPERATORS = ["&&", "||", "==", "!=", "<=", ">=", "<", ">", "+", "-", "*", "/", "!", "="];
const PUNCTUATION = [";", ",", ":", ".", "{", "}", "(", ")", "[", "]"];

/**
 * The lexemes of `text`, each `{ kind, line, start, end, text }` on one line
 * (a block comment over several lines is one lexeme per line). Kinds: doc,
 * comment, block, keyword, state-keyword, boolean, pi, number, state, type,
 * builtin, machine-name, name, operator, punctuation, unknown.
 */
export function lex(text) {
    const lines = text.split(/\r?\n/);
    const raw = [];
    let inBlock = false;
    lines.forEach((line, n) => {
        let i = 0;
        const push = (kind, start, end) => raw.push({ kind, line: n, start, end, text: line.slice(start, end) });
        while (i < line.length) {
            if (inBlock) {
                const close = line.indexOf("*/", i);
                const end = close < 0 ? line.length : close + 2;
                push("block", i, end);
                i = end;
                inBlock = close < 0;
                continue;
            }
            const rest = line.slice(i);
            let m;
            if (/^\s/.test(rest)) {
                i += 1;
            } else if (rest.startsWith("///") && !rest.startsWith("////")) {
                push("doc", i, line.length);
                i = line.length;
            } else if (rest.startsWith("//")) {
                push("comment", i, line.length);
                i = line.length;
            } else if (rest.startsWith("/*")) {
                const close = line.indexOf("*/", i + 2);
                const end = close < 0 ? line.length : close + 2;
                push("block", i, end);
                inBlock = close < 0;
                i = end;
            } else if ((m = /^(?:\d+(?:\.\d+)?|\.\d+)(?:[eE][+-]?\d+)?/.exec(rest))) {
                push("number", i, i + m[0].length);
                i += m[0].length;
            } else if ((m = /^[A-Za-z_][A-Za-z0-9_]*/.exec(rest))) {
                push("word", i, i + m[0].length);
                i += m[0].length;
            } else if ((m = OPERATORS.find((op) => rest.startsWith(op)))) {
                push("operator", i, i + m.length);
                i += m.length;
            } else if ((m = PUNCTUATION.find((p) => rest.startsWith(p)))) {
                push("punctuation", i, i + 1);
                i += 1;
            } else {
                push("unknown", i, i + 1);
                i += 1;
            }
        }
    });
    return classify(raw);
}

/** Gives words their kind from the tokens around them. */
function classify(raw) {
    const significant = raw.filter((t) => !["doc", "comment", "block"].includes(t.kind));
    let inStateList = false;
    significant.forEach((token, k) => {
        const previous = significant[k - 1];
        const next = significant[k + 1];
        if (token.kind === "punctuation" && token.text === ";") inStateList = false;
        if (token.kind !== "word") return;
        const word = token.text;
        if (KEYWORDS.has(word)) {
            token.kind = "keyword";
            if (["states", "start", "final"].includes(word)) inStateList = true;
        } else if (word === "state") {
            token.kind = "state-keyword";
        } else if (word === "true" || word === "false") {
            token.kind = "boolean";
        } else if (word === "pi") {
            token.kind = "pi";
        } else if (previous && previous.text === "machine") {
            token.kind = "machine-name";
        } else if (inStateList || (previous && previous.text === "return")) {
            token.kind = "state";
        } else if (previous && previous.text === ":" && TYPES.has(word)) {
            token.kind = "type";
        } else if (next && next.text === "(" && BUILTINS.has(word)) {
            token.kind = "builtin";
        } else if (/^[A-Z][A-Z0-9_]*$/.test(word)) {
            token.kind = "state";
        } else {
            token.kind = "name";
        }
    });
    return raw;
}
