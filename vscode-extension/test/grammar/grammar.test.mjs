// The TextMate grammar over every `.rsm` under samples/ (found now, so new
// samples are covered without editing this file) and the grammar's highlight
// fixtures: each piece of text gets the scope SPEC §1 says it is, by an
// independent lexer (lexer.mjs). Then exact scopes on samples/fig3.
import assert from "node:assert/strict";
import { readdirSync, readFileSync, statSync } from "node:fs";
import { join, relative } from "node:path";
import { describe, it, before } from "node:test";

import { lex } from "./lexer.mjs";
import { loadGrammar, repoRoot, tokenize } from "./textmate.mjs";

/** What scope prefix each lexeme kind must carry. */
const EXPECTED = {
    doc: ["comment.line.documentation.rsm"],
    comment: ["comment.line.double-slash.rsm"],
    block: ["comment.block.rsm"],
    keyword: ["keyword."],
    "state-keyword": ["variable.language.state.rsm"],
    boolean: ["constant.language.boolean.rsm"],
    pi: ["constant.language.pi.rsm"],
    number: ["constant.numeric.decimal.rsm"],
    state: ["constant.other.state.rsm"],
    type: ["support.type.primitive.rsm"],
    builtin: ["support.function.builtin.rsm"],
    "machine-name": ["entity.name.type.machine.rsm"],
    name: ["variable.", "entity.name."],
    operator: ["keyword.operator."],
    punctuation: ["punctuation."],
};

function rsmFilesUnder(dir) {
    const found = [];
    for (const entry of readdirSync(dir)) {
        if (entry === "node_modules" || entry === "target" || entry.startsWith(".")) continue;
        const path = join(dir, entry);
        if (statSync(path).isDirectory()) found.push(...rsmFilesUnder(path));
        else if (entry.endsWith(".rsm")) found.push(path);
    }
    return found.sort();
}

const samples = rsmFilesUnder(join(repoRoot, "samples"));
const fixtures = rsmFilesUnder(join(repoRoot, "grammar", "test", "highlight"));

let grammar;
before(async () => {
    grammar = await loadGrammar();
});

/** The TextMate tokens overlapping a lexeme. */
function overlapping(tokens, lexeme) {
    return tokens.filter(
        (t) => t.line === lexeme.line && t.start < lexeme.end && t.end > lexeme.start,
    );
}

function hasScope(token, prefixes) {
    return token.scopes.some((s) => prefixes.some((p) => s.startsWith(p)));
}

function checkFile(path) {
    const text = readFileSync(path, "utf8");
    const tokens = tokenize(grammar, text);
    const lexemes = lex(text);
    const counts = {};
    const failures = [];
    for (const lexeme of lexemes) {
        counts[lexeme.kind] = (counts[lexeme.kind] ?? 0) + 1;
        assert.notEqual(lexeme.kind, "unknown", `${relative(repoRoot, path)}:${lexeme.line + 1}: unexpected character ${lexeme.text}`);
        const prefixes = EXPECTED[lexeme.kind];
        for (const token of overlapping(tokens, lexeme)) {
            if (!hasScope(token, prefixes)) {
                failures.push(
                    `${relative(repoRoot, path)}:${lexeme.line + 1}:${token.start + 1} ${JSON.stringify(token.text)} ` +
                        `(a ${lexeme.kind}) has ${token.scopes.join(" ")}, expected ${prefixes.join(" or ")}`,
                );
            }
            // Nothing but a comment may look like one, and no comment like code.
            const isComment = token.scopes.some((s) => s.startsWith("comment."));
            assert.equal(isComment, ["doc", "comment", "block"].includes(lexeme.kind), `${relative(repoRoot, path)}:${lexeme.line + 1}: ${token.text}`);
        }
    }
    // Every visible character is coloured by some rule of the grammar.
    for (const token of tokens) {
        if (token.text.trim() !== "" && token.scopes.length < 2) {
            failures.push(`${relative(repoRoot, path)}:${token.line + 1}:${token.start + 1} ${JSON.stringify(token.text)} has no scope but source.rsm`);
        }
        assert.equal(token.scopes[0], "source.rsm");
    }
    assert.deepEqual(failures, []);
    return counts;
}

describe("every .rsm under samples/", () => {
    it("finds the samples", () => {
        assert.ok(samples.length >= 1, "no .rsm under samples/");
        assert.ok(samples.some((p) => p.endsWith(join("fig3", "attacker.rsm"))));
    });
    for (const path of samples) {
        it(`scopes ${relative(repoRoot, path)} as the spec lexes it`, () => {
            const counts = checkFile(path);
            // A machine has at least its keywords, states and a number or two.
            assert.ok(counts.keyword > 0 && counts.state > 0, JSON.stringify(counts));
        });
    }
});

describe("the tree-sitter highlight fixtures", () => {
    for (const path of fixtures) {
        it(`scopes ${relative(repoRoot, path)} as the spec lexes it`, () => {
            checkFile(path);
        });
    }
});

describe("samples/fig3/attacker.rsm", () => {
    const path = join(repoRoot, "samples", "fig3", "attacker.rsm");
    let text;
    let tokens;
    before(() => {
        text = readFileSync(path, "utf8");
        tokens = tokenize(grammar, text);
    });

    /** The innermost scope of the `occurrence`th `word` on the first line containing `context`. */
    function scope(context, word, occurrence = 0) {
        const lines = text.split("\n");
        const line = lines.findIndex((l) => l.includes(context));
        assert.ok(line >= 0, `no line contains ${context}`);
        let column = lines[line].indexOf(context) - 1;
        for (let k = 0; k <= occurrence; k++) {
            column = lines[line].indexOf(word, column + 1);
            assert.ok(column >= 0, `no ${word} in ${lines[line]}`);
        }
        const token = tokens.find((t) => t.line === line && t.start <= column && t.end > column);
        assert.ok(token, `no token at ${line + 1}:${column + 1}`);
        assert.equal(token.text.trim(), word, `the token at ${word} is ${JSON.stringify(token.text)}`);
        return token.scopes.at(-1);
    }

    /** Whether every token from `from` to the end of the line containing `context` has `name`. */
    function restOfLineHas(context, from, name) {
        const lines = text.split("\n");
        const line = lines.findIndex((l) => l.includes(context));
        const column = lines[line].indexOf(from);
        const rest = tokens.filter((t) => t.line === line && t.end > column);
        return rest.length > 0 && rest.every((t) => t.scopes.includes(name));
    }

    it("doc comments and comments", () => {
        assert.ok(restOfLineHas("/// Simplified", "///", "comment.line.documentation.rsm"));
        assert.ok(restOfLineHas("/// Largest", "///", "comment.line.documentation.rsm"));
        assert.ok(restOfLineHas("start START;", "//", "comment.line.double-slash.rsm"));
        assert.ok(restOfLineHas("var lastKick", "//", "comment.line.double-slash.rsm"));
        assert.equal(scope("start START;", ";"), "punctuation.terminator.statement.rsm");
    });

    it("the machine and its states", () => {
        assert.equal(scope("machine Attacker", "machine"), "keyword.declaration.machine.rsm");
        assert.equal(scope("machine Attacker", "Attacker"), "entity.name.type.machine.rsm");
        assert.equal(scope("states START", "states"), "keyword.declaration.states.rsm");
        for (const state of ["START", "GOTO", "KICK", "END"]) {
            assert.equal(scope("states START", state), "constant.other.state.rsm", state);
        }
        assert.equal(scope("start START;", "START"), "constant.other.state.rsm");
        assert.equal(scope("final END;", "final"), "keyword.declaration.final.rsm");
        assert.equal(scope("final END;", "END"), "constant.other.state.rsm");
    });

    it("inputs, vars and their types", () => {
        assert.equal(scope("input ballLoc", "input"), "keyword.declaration.input.rsm");
        assert.equal(scope("input ballLoc", "ballLoc"), "variable.other.readonly.declaration.rsm");
        assert.equal(scope("input ballLoc", "vec2"), "support.type.primitive.rsm");
        assert.equal(scope("input time", "num"), "support.type.primitive.rsm");
        assert.equal(scope("var lastKick", "var"), "keyword.declaration.var.rsm");
    });

    it("parameters, numbers, pi and bounds", () => {
        assert.equal(scope("param maxDist", "param"), "keyword.declaration.param.rsm");
        assert.equal(scope("param maxDist", "maxDist"), "variable.parameter.declaration.rsm");
        assert.equal(scope("param maxDist", "80"), "constant.numeric.decimal.rsm");
        assert.equal(scope("param maxDist", "in"), "keyword.other.in.rsm");
        assert.equal(scope("param maxDist", "500"), "constant.numeric.decimal.rsm");
        assert.equal(scope("param aimMargin", "pi"), "constant.language.pi.rsm");
        assert.equal(scope("param aimMargin", "/", 0), "keyword.operator.arithmetic.rsm");
        assert.equal(scope("param viewAng", "6"), "constant.numeric.decimal.rsm");
    });

    it("the transition", () => {
        assert.equal(scope("transition {", "transition"), "keyword.declaration.transition.rsm");
        assert.equal(scope("if (state == START)", "if"), "keyword.control.conditional.rsm");
        assert.equal(scope("if (state == START)", "state"), "variable.language.state.rsm");
        assert.equal(scope("if (state == START)", "=="), "keyword.operator.comparison.rsm");
        assert.equal(scope("if (state == START)", "START"), "constant.other.state.rsm");
        assert.equal(scope("} else if (state == GOTO)", "else"), "keyword.control.conditional.rsm");
        assert.equal(scope("let relLoc", "let"), "keyword.declaration.let.rsm");
        assert.equal(scope("let relLoc", "relLoc"), "variable.other.local.declaration.rsm");
        assert.equal(scope("let relLoc", "ballLoc"), "variable.other.rsm");
        assert.equal(scope("let aimErr", "angle_mod"), "support.function.builtin.rsm");
        // `vec2` is a function here, a type in a declaration.
        assert.equal(scope("let robotYAxis", "vec2"), "support.function.builtin.rsm");
        assert.equal(scope("let robotYAxis", "sin"), "support.function.builtin.rsm");
        assert.equal(scope("let maxYLoc", "*"), "keyword.operator.arithmetic.rsm");
        assert.equal(scope("if (aimErr < aimMargin", "&&"), "keyword.operator.logical.rsm");
        assert.equal(scope("if (aimErr < aimMargin", "<"), "keyword.operator.comparison.rsm");
        assert.equal(scope("return KICK", "return"), "keyword.control.return.rsm");
        assert.equal(scope("return KICK", "KICK"), "constant.other.state.rsm");
        assert.equal(scope("return state;", "state"), "variable.language.state.rsm");
        assert.equal(scope("return state;", ";"), "punctuation.terminator.statement.rsm");
    });
});

describe("the grammar on its own", () => {
    it("doc comments need exactly three slashes", () => {
        const tokens = tokenize(grammar, "/// doc\n//// not doc\n// plain\n///\n");
        assert.equal(tokens[0].scopes.at(-2) ?? tokens[0].scopes.at(-1), "comment.line.documentation.rsm");
        const line1 = tokens.filter((t) => t.line === 1);
        assert.ok(line1.every((t) => t.scopes.includes("comment.line.double-slash.rsm")));
        const line3 = tokens.filter((t) => t.line === 3);
        assert.ok(line3.every((t) => t.scopes.includes("comment.line.documentation.rsm")));
    });

    it("block comments span lines and numbers take every form of the spec", () => {
        const tokens = tokenize(grammar, "/* one\n two */ param p = .5 + 1e-3 - 2.5E+2;");
        assert.ok(tokens.filter((t) => t.line === 0).every((t) => t.scopes.includes("comment.block.rsm")));
        const numbers = tokens.filter((t) => t.scopes.includes("constant.numeric.decimal.rsm")).map((t) => t.text);
        assert.deepEqual(numbers, [".5", "1e-3", "2.5E+2"]);
        const param = tokens.find((t) => t.text === "param");
        assert.ok(!param.scopes.some((s) => s.startsWith("comment")));
    });

    it("an unknown type after a colon is still a type", () => {
        const tokens = tokenize(grammar, "input x: vector;");
        assert.ok(tokens.find((t) => t.text === "vector").scopes.includes("entity.name.type.rsm"));
    });
});
