// schemas/srtr.toml.schema.json, the schema Even Better TOML (taplo) reads
// for srtr.toml: every project under samples/ and tests/fixtures/ passes it,
// projects the reader rejects fail it where the reader does, and its keys are
// the reader's own lists (core/src/project.rs and project/), read from the
// Rust source so that a key added there fails here until the schema has it.
// A real TOML parser (smol-toml) and a real validator (Ajv, draft-07); and
// taplo itself (@taplo/cli, the engine of Even Better TOML), given the
// schema as the `file://` URI the extension associates (toml_schema.ts).
import assert from "node:assert/strict";
import { spawnSync } from "node:child_process";
import { mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, statSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import * as path from "node:path";
import { describe, it } from "node:test";
import { pathToFileURL } from "node:url";

import Ajv, { type ErrorObject } from "ajv";
import { parse } from "smol-toml";

// test/unit/ here, out/test/ once bundled: both two folders below the extension.
const extensionRoot = path.resolve(__dirname, "..", "..");
const repoRoot = path.resolve(extensionRoot, "..");

type Schema = { [key: string]: unknown };

const schemaFile = path.join(extensionRoot, "schemas", "srtr.toml.schema.json");
const schema = JSON.parse(readFileSync(schemaFile, "utf8")) as Schema;
const validate = new Ajv({ allErrors: true }).compile(schema);

/** The schema's errors for `text`, or [] when it is valid. */
function errors(text: string): ErrorObject[] {
    return validate(parse(text)) ? [] : [...(validate.errors ?? [])];
}

function describeErrors(found: ErrorObject[]): string {
    return found.map((e) => `${e.instancePath || "/"} ${e.message ?? e.keyword}`).join("; ");
}

function projectsUnder(dir: string): string[] {
    const found: string[] = [];
    for (const entry of readdirSync(dir)) {
        if (entry === "node_modules" || entry === "target" || entry.startsWith(".")) continue;
        const file = path.join(dir, entry);
        if (statSync(file).isDirectory()) found.push(...projectsUnder(file));
        else if (entry === "srtr.toml") found.push(file);
    }
    return found.sort();
}

const projects = ["samples", path.join("tests", "fixtures")].flatMap((dir) => projectsUnder(path.join(repoRoot, dir)));

describe("every srtr.toml in the repository is valid", () => {

    it("finds the samples' and the fixtures' projects", () => {
        const names = projects.map((p) => path.relative(repoRoot, p));
        assert.ok(names.includes(path.join("samples", "fig3", "srtr.toml")), names.join(", "));
        assert.ok(names.includes(path.join("samples", "ros2", "srtr.toml")), names.join(", "));
        assert.ok(names.includes(path.join("tests", "fixtures", "deploy", "srtr.toml")), names.join(", "));
    });

    for (const project of projects) {
        it(path.relative(repoRoot, project), () => {
            const found = errors(readFileSync(project, "utf8"));
            assert.deepEqual(found, [], describeErrors(found));
        });
    }
});

/** A project file with `rest` after its machine. */
function project(rest: string): string {
    return `machine = "attacker.rsm"\n${rest}`;
}

const ROS = `
[traces.game3]
path = "bags/game3"
tick = "/attacker/state"
state = "/attacker/state.data"
`;

describe("what the reader accepts, the schema accepts", () => {
    const valid: [string, string][] = [
        ["only a machine", project("")],
        ["a trace with an MCAP topic", project('[traces]\ngame3 = { path = "traces/game3.mcap", topic = "/attacker/trace" }\n')],
        ["trace names with `-`, `.` and letters beyond ASCII", project('[traces]\n"run-1.a" = "a.jsonl"\n"lauf_ü" = "b.jsonl"\n')],
        ["a correction at a time", project('[traces]\nrun1 = "r.jsonl"\n[[corrections]]\ntrace = "run1"\ntime = 12.35\nexpect = "KICK"\n')],
        ["expect_not, one state or a list", project('[[corrections]]\ntrace = "r"\nt = 1\nexpect_not = "KICK"\n[[corrections]]\ntrace = "r"\nt = 2\nexpect_not = ["KICK", "END"]\n')],
        ["keeps: a whole trace, a stretch, and by time", project('[[keep]]\ntrace = "good1"\n[[keep]]\ntrace = "run1"\nfrom = 0\nto = 400\n[[keep]]\ntrace = "game3"\nfrom_time = 1.5\n')],
        ["keep_weight and placement", project('[repair]\nkeep_weight = "auto"\nplacement = "center"\n') + '[[keep]]\ntrace = "a"\n'],
        ["a numeric keep_weight", project("[repair]\nkeep_weight = 0.05\nplacement = \"edge\"\n")],
        ["a ROS 2 mapping with every key", project(`${ROS}max_age_ms = 200\nmsg_path = ["../ros_ws/install"]\n[traces.game3.inputs]\nrobotAng = { field = "/odom.pose.pose.orientation", as = "yaw" }\ntime = "stamp"\nclock = { field = "stamp" }\n[traces.game3.vars]\nlastKick = "/attacker/last_kick.data"\n`)],
        ["a state read as a table", project('[traces.g]\npath = "b"\ntick = "/s"\nstate = { field = "/s.data" }\n')],
        ["fields with initial, their own max_age_ms and header stamps as seconds", project(`${ROS}[traces.game3.inputs]\nballLoc = { field = "/vision/ball.pose.position", initial = [0, 0], max_age_ms = 500 }\nkicked = { field = "/k.data", initial = false }\nt0 = { field = "/b.header.stamp", as = "seconds", initial = -1.5 }\nwall = { field = "/b.header.stamp", as = "unix_seconds" }\n`)],
        ["a state with an initial name", project('[traces.g]\npath = "b"\ntick = "/t"\nstate = { field = "/s.data", initial = "WAIT", max_age_ms = 1000 }\n')],
        ["deploy to every node", project('[deploy]\nfile = "config/a.yaml"\nnode = "/**"\n')],
        ["deploy to a namespaced node", project('[deploy]\nfile = "config/a.yaml"\nnode = "/ns/attacker"\n[deploy.names]\nmaxDist = "kick.max_dist"\n')],
    ];
    for (const [name, text] of valid) {
        it(name, () => {
            const found = errors(text);
            assert.deepEqual(found, [], describeErrors(found));
        });
    }
});

describe("what the reader rejects, the schema rejects", () => {
    // Each: the project, and where the schema must say it is wrong (the
    // instance path of an error, as the editor underlines it).
    const invalid: [string, string, string][] = [
        ["an unknown top-level key", project('colour = "red"\n'), ""],
        ["an unknown key in [repair]", project("[repair]\npenaltyy = 2\n"), "/repair"],
        ["cost = \"cheap\"", project('[repair]\ncost = "cheap"\n'), "/repair/cost"],
        ["penalty = 0", project("[repair]\npenalty = 0\n"), "/repair/penalty"],
        ["a timeout that is not an integer", project("[repair]\ntimeout_ms = 1.5\n"), "/repair/timeout_ms"],
        ["no machine", '[repair]\ncost = "range"\n', ""],
        ["an empty machine", 'machine = ""\n', "/machine"],
        ["a correction without expect", project('[traces]\nrun1 = "r.jsonl"\n[[corrections]]\ntrace = "run1"\nt = 5\n'), "/corrections/0"],
        ["a correction without t or time", project('[[corrections]]\ntrace = "run1"\nexpect = "KICK"\n'), "/corrections/0"],
        ["a correction with both t and time", project('[[corrections]]\ntrace = "run1"\nt = 5\ntime = 5.0\nexpect = "KICK"\n'), "/corrections/0"],
        ["a negative t", project('[[corrections]]\ntrace = "run1"\nt = -1\nexpect = "KICK"\n'), "/corrections/0/t"],
        ["a correction with expect and expect_not", project('[[corrections]]\ntrace = "run1"\nt = 5\nexpect = "KICK"\nexpect_not = "GOTO"\n'), "/corrections/0"],
        ["an empty expect_not", project('[[corrections]]\ntrace = "run1"\nt = 5\nexpect_not = []\n'), "/corrections/0/expect_not"],
        ["a keep without trace", project("[[keep]]\nfrom = 1\n"), "/keep/0"],
        ["a keep with from and from_time", project('[[keep]]\ntrace = "r"\nfrom = 1\nfrom_time = 1.0\n'), "/keep/0"],
        ["an unknown key in a keep", project('[[keep]]\ntrace = "r"\nuntil = 3\n'), "/keep/0"],
        ["keep_weight = 0", project("[repair]\nkeep_weight = 0\n"), "/repair/keep_weight"],
        ["keep_weight = \"some\"", project('[repair]\nkeep_weight = "some"\n'), "/repair/keep_weight"],
        ["placement = \"middle\"", project('[repair]\nplacement = "middle"\n'), "/repair/placement"],
        ["an unknown key in a correction", project('[[corrections]]\ntrace = "run1"\nt = 5\nexpect = "KICK"\nwhy = "x"\n'), "/corrections/0"],
        ["a trace name with a space", project('[traces]\n"run 1" = "r.jsonl"\n'), "/traces"],
        ["a trace table without path", project('[traces]\nrun1 = { topic = "/t" }\n'), "/traces/run1"],
        ["a ROS 2 mapping with topic", project(`${ROS}topic = "/srtr/trace"\n`), "/traces/game3"],
        ["a ROS 2 mapping without state", project('[traces.g]\npath = "b"\ntick = "/s"\n'), "/traces/g"],
        ["a tick with a field", project('[traces.g]\npath = "b"\ntick = "/s.data"\nstate = "/s.data"\n'), "/traces/g/tick"],
        ["a field without its topic", project(`${ROS}[traces.game3.inputs]\nballLoc = "vision/ball.point"\n`), "/traces/game3/inputs/ballLoc"],
        ["the state as stamp", project('[traces.g]\npath = "b"\ntick = "/s"\nstate = "stamp"\n'), "/traces/g/state"],
        ["as = \"pitch\"", project(`${ROS}[traces.game3.inputs]\nrobotAng = { field = "/odom.pose.pose.orientation", as = "pitch" }\n`), "/traces/game3/inputs/robotAng/as"],
        ["the yaw of stamp", project(`${ROS}[traces.game3.inputs]\nt = { field = "stamp", as = "yaw" }\n`), "/traces/game3/inputs/t/field"],
        ["an initial for stamp", project(`${ROS}[traces.game3.inputs]\nt = { field = "stamp", initial = 0 }\n`), "/traces/game3/inputs/t/field"],
        ["an initial of three numbers", project(`${ROS}[traces.game3.inputs]\nb = { field = "/b.point", initial = [0, 0, 0] }\n`), "/traces/game3/inputs/b/initial"],
        ["a field's max_age_ms of 0", project(`${ROS}[traces.game3.inputs]\nb = { field = "/b.point", max_age_ms = 0 }\n`), "/traces/game3/inputs/b/max_age_ms"],
        ["msg_path as a string", project(`${ROS}msg_path = "../ros_ws/install"\n`), "/traces/game3/msg_path"],
        ["deploy without node", project('[deploy]\nfile = "config/a.yaml"\n'), "/deploy"],
        ["a node with a space", project('[deploy]\nfile = "config/a.yaml"\nnode = "my node"\n'), "/deploy/node"],
        ["a ROS parameter name with an empty part", project('[deploy]\nfile = "a.yaml"\nnode = "a"\n[deploy.names]\nmaxDist = "kick..max_dist"\n'), "/deploy/names/maxDist"],
        ["an unknown key in [deploy]", project('[deploy]\nfile = "a.yaml"\nnode = "a"\nnamespace = "/ns"\n'), "/deploy"],
    ];
    for (const [name, text, where] of invalid) {
        it(name, () => {
            const found = errors(text);
            assert.ok(found.length > 0, "the schema accepts it");
            assert.ok(
                found.some((e) => e.instancePath === where),
                `no error at ${where || "/"}: ${describeErrors(found)}`,
            );
        });
    }
});

/** The string literals of `const NAME: [&str; N] = [...]` in a Rust file of core/src/project/. */
function readerKeys(file: string, name: string): string[] {
    const source = readFileSync(path.join(repoRoot, "core", "src", file), "utf8");
    const match = new RegExp(`const ${name}: \\[&str; \\d+\\] =\\s*\\[([^\\]]*)\\]`).exec(source);
    assert.ok(match, `no ${name} in core/src/${file}`);
    return [...match[1].matchAll(/"([^"]*)"/g)].map((m) => m[1]).sort();
}

function definition(name: string): Schema {
    return (schema["definitions"] as Record<string, Schema>)[name];
}

function keysOf(node: Schema): string[] {
    return Object.keys(node["properties"] as Schema).sort();
}

describe("the schema's keys are the reader's", () => {
    it("at the top (TOP_KEYS)", () => {
        assert.deepEqual(keysOf(schema), readerKeys("project.rs", "TOP_KEYS"));
    });
    it("in [repair] (REPAIR_KEYS)", () => {
        assert.deepEqual(keysOf(definition("repair")), readerKeys("project.rs", "REPAIR_KEYS"));
    });
    it("in a trace file's table (TRACE_KEYS)", () => {
        assert.deepEqual(keysOf(definition("traceFile")), readerKeys("project.rs", "TRACE_KEYS"));
    });
    it("in [[corrections]] (CORRECTION_KEYS)", () => {
        assert.deepEqual(keysOf(definition("correction")), readerKeys("project.rs", "CORRECTION_KEYS"));
    });
    it("in [[keep]] (KEEP_KEYS)", () => {
        assert.deepEqual(keysOf(definition("keep")), readerKeys("project.rs", "KEEP_KEYS"));
    });
    it("in a ROS 2 mapping (MAPPING_KEYS but `topic`, which the reader lists to reject it)", () => {
        const reader = readerKeys(path.join("project", "mapping.rs"), "MAPPING_KEYS").filter((k) => k !== "topic");
        assert.deepEqual(keysOf(definition("rosMapping")), reader);
    });
    it("in a field written as a table (FIELD_KEYS)", () => {
        const fieldTable = (definition("fieldOrStamp")["anyOf"] as Schema[])[1];
        assert.deepEqual(keysOf(fieldTable), readerKeys(path.join("project", "mapping.rs"), "FIELD_KEYS"));
    });
    it("that make a trace a ROS 2 mapping (is_ros_mapping)", () => {
        const source = readFileSync(path.join(repoRoot, "core", "src", "project.rs"), "utf8");
        const match = /fn is_ros_mapping[^{]*\{\s*\[([^\]]*)\]/.exec(source);
        assert.ok(match, "no is_ros_mapping in core/src/project.rs");
        const reader = [...match[1].matchAll(/"([^"]*)"/g)].map((m) => m[1]).sort();
        const branches = (definition("trace")["if"] as Schema)["anyOf"] as { required: string[] }[];
        assert.deepEqual(branches.flatMap((b) => b.required).sort(), reader);
    });
    it("in [deploy] (DEPLOY_KEYS)", () => {
        assert.deepEqual(keysOf(definition("deploy")), readerKeys(path.join("project", "deploy_section.rs"), "DEPLOY_KEYS"));
    });
    it("in [codegen] (CODEGEN_KEYS)", () => {
        assert.deepEqual(keysOf(definition("codegen")), readerKeys(path.join("project", "codegen_section.rs"), "CODEGEN_KEYS"));
    });
});

describe("every key has a description", () => {
    it("for the hover and the completion", () => {
        const missing: string[] = [];
        const walk = (node: unknown, where: string): void => {
            if (Array.isArray(node)) {
                node.forEach((item, i) => walk(item, `${where}/${i}`));
                return;
            }
            if (typeof node !== "object" || node === null) return;
            const properties = (node as Schema)["properties"];
            if (typeof properties === "object" && properties !== null) {
                for (const [key, value] of Object.entries(properties as Record<string, Schema>)) {
                    const described = typeof value["description"] === "string" || typeof value["$ref"] === "string";
                    // A key whose schema is only a narrowing (an `if`/`then`) is described where it is defined.
                    if (!described && !where.endsWith("/then")) missing.push(`${where}/properties/${key}`);
                }
            }
            for (const [key, value] of Object.entries(node as Schema)) walk(value, `${where}/${key}`);
        };
        walk(schema, "");
        for (const [name, node] of Object.entries(schema["definitions"] as Record<string, Schema>)) {
            const branches = (node["anyOf"] as Schema[] | undefined) ?? [node];
            for (const branch of branches) {
                if (typeof branch["description"] !== "string" && typeof branch["$ref"] !== "string") missing.push(`/definitions/${name}`);
            }
        }
        assert.deepEqual(missing, []);
    });
});

/** `taplo check` of `files` against the schema at `schemaUri`: its exit status and what it printed. */
function taploCheck(schemaUri: string, files: string[]): { status: number | null; output: string } {
    const cli = path.join(extensionRoot, "node_modules", "@taplo", "cli");
    const bin = (JSON.parse(readFileSync(path.join(cli, "package.json"), "utf8")) as { bin: { taplo: string } }).bin.taplo;
    // No taplo config of the repository's, no colours, no schema catalogs: only the schema given.
    const args = [path.join(cli, bin), "check", "--no-auto-config", "--colors", "never", "--schema", schemaUri, ...files];
    const run = spawnSync(process.execPath, args, { encoding: "utf8", timeout: 60_000 });
    return { status: run.status, output: `${run.stdout}${run.stderr}` };
}

/**
 * taplo's errors by file: every `error: MESSAGE` followed by the file it is
 * in (`┌─ FILE:LINE:COLUMN`), without the source excerpts and log lines.
 */
function taploErrors(output: string): Map<string, Set<string>> {
    const found = new Map<string, Set<string>>();
    for (const [, message, file] of output.matchAll(/^error: (.*)\n\s*┌─ (.*):\d+:\d+$/gm)) {
        found.set(file, (found.get(file) ?? new Set()).add(message));
    }
    return found;
}

describe("taplo, Even Better TOML's engine, reads the schema from its file:// URI", () => {
    const schemaUri = pathToFileURL(schemaFile).href;

    it("and accepts every srtr.toml of the samples and fixtures", () => {
        const { status, output } = taploCheck(schemaUri, projects);
        assert.equal(status, 0, output);
        // It checked them all, not none.
        assert.match(output, new RegExp(`found files total=${projects.length} `), output);
    });

    it("and rejects wrong projects, naming the problem of each", () => {
        const wrong = mkdtempSync(path.join(tmpdir(), "srtr-taplo-"));
        try {
            // Each: the project, and what taplo must say of it. One run for
            // them all: taplo takes seconds to start.
            const rejected: [string, string][] = [
                [project('colour = "red"\n'), "Additional properties are not allowed ('colour' was unexpected)"],
                [project('[repair]\ncost = "cheap"\n'), '"cheap" is not one of ["absolute","relative","range"]'],
                [project('[traces]\nrun1 = "r.jsonl"\n[[corrections]]\ntrace = "run1"\nt = 5\n'), '"expect" is a required property'],
            ];
            const files = rejected.map(([text], i) => {
                mkdirSync(path.join(wrong, String(i)));
                const file = path.join(wrong, String(i), "srtr.toml");
                writeFileSync(file, text);
                return file;
            });
            const { status, output } = taploCheck(schemaUri, files);
            assert.notEqual(status, 0, output);
            const errors = taploErrors(output);
            rejected.forEach(([, problem], i) => {
                assert.deepEqual([...(errors.get(files[i]) ?? [])], [problem], output);
            });
        } finally {
            rmSync(wrong, { recursive: true, force: true });
        }
    });
});
