// The quick pick rows built from a `srtr.listTimesteps` answer, the status
// bar's text, and the rewriting of the server's lens commands.
import assert from "node:assert/strict";
import { describe, it } from "node:test";

import type { TimestepListing } from "../../src/lsp_ext";
import { findProjectFile } from "../../src/project";
import {
    parseTimestep,
    rewriteLensCommand,
    correctionArguments,
    correctionChoices,
    expectation,
    keepArguments,
    keepEnds,
    stateItems,
    statusText,
    statusTooltip,
    timestepItems,
} from "../../src/timesteps";

/** What the server answers for samples/fig3 (lsp/tests/server.rs), cut to three timesteps. */
const FIG3: TimestepListing = {
    traces: [
        {
            name: "run1",
            len: 3,
            first: 4,
            last: 6,
            timesteps: [
                { t: 4, state: "GOTO" },
                { t: 5, state: "GOTO" },
                { t: 6, state: "KICK" },
            ],
        },
    ],
    corrections: [
        { trace: "run1", t: 5, expect: "KICK", state: "GOTO", note: "should have kicked" },
    ],
    selected: { trace: "run1", t: 5 },
    states: ["START", "GOTO", "KICK", "END"],
};

describe("timestepItems", () => {
    it("lists corrections first, then each trace's timesteps with the recorded state", () => {
        assert.deepEqual(timestepItems(FIG3), [
            { kind: "separator", label: "Corrections" },
            {
                kind: "timestep",
                label: "run1 t=5",
                description: "recorded GOTO, expected KICK (selected)",
                detail: "should have kicked",
                target: { trace: "run1", t: 5 },
                selected: true,
            },
            { kind: "separator", label: "run1: 3 timesteps, t=4–6" },
            { kind: "timestep", label: "run1 t=4", description: "GOTO", target: { trace: "run1", t: 4 }, selected: false },
            { kind: "timestep", label: "run1 t=5", description: "GOTO (selected)", target: { trace: "run1", t: 5 }, selected: true },
            { kind: "timestep", label: "run1 t=6", description: "KICK", target: { trace: "run1", t: 6 }, selected: false },
        ]);
    });

    it("asks for t on a trace too long to list, and shows an empty trace as empty", () => {
        const items = timestepItems({
            traces: [
                { name: "game3", len: 100000, first: 0, last: 99999, timesteps: null },
                { name: "empty", len: 0, first: null, last: null, timesteps: [] },
            ],
            corrections: [{ trace: "game3", t: 7, expect: "END", state: null, note: null }],
            selected: null,
            states: ["A"],
        });
        assert.deepEqual(items, [
            { kind: "separator", label: "Corrections" },
            {
                kind: "timestep",
                label: "game3 t=7",
                description: "recorded no such timestep, expected END",
                target: { trace: "game3", t: 7 },
                selected: false,
            },
            { kind: "separator", label: "game3: 100000 timesteps, t=0–99999" },
            {
                kind: "ask",
                label: "game3: enter a timestep…",
                description: "too long to list; t=0–99999",
                trace: "game3",
                first: 0,
                last: 99999,
            },
            { kind: "separator", label: "empty: 0 timesteps" },
        ]);
    });

    it("shows a ROS 2 recording's tick times, and leaves out a correction whose time names no tick", () => {
        const items = timestepItems({
            traces: [
                {
                    name: "run1",
                    len: 2,
                    first: 4,
                    last: 5,
                    timesteps: [
                        { t: 4, state: "GOTO", time: 4.0 },
                        { t: 5, state: "GOTO", time: 5.25 },
                    ],
                },
            ],
            corrections: [
                { trace: "run1", t: 5, time: 5.3, expect: "KICK", state: "GOTO", note: null },
                { trace: "run1", t: null, time: 99, expect: "KICK", state: null, note: null },
            ],
            selected: null,
            states: ["GOTO", "KICK"],
        });
        assert.deepEqual(items, [
            { kind: "separator", label: "Corrections" },
            {
                kind: "timestep",
                label: "run1 t=5",
                description: "recorded GOTO, expected KICK, time 5.3 s",
                target: { trace: "run1", t: 5 },
                selected: false,
            },
            { kind: "separator", label: "run1: 2 timesteps, t=4–5" },
            { kind: "timestep", label: "run1 t=4", description: "GOTO at 4.000 s", target: { trace: "run1", t: 4 }, selected: false },
            { kind: "timestep", label: "run1 t=5", description: "GOTO at 5.250 s", target: { trace: "run1", t: 5 }, selected: false },
        ]);
    });

    it("has no corrections section without corrections", () => {
        const items = timestepItems({ ...FIG3, corrections: [], selected: null });
        assert.equal(items[0]?.kind, "separator");
        assert.equal(items[0]?.label, "run1: 3 timesteps, t=4–6");
        assert.ok(items.every((i) => i.kind !== "timestep" || !i.selected));
    });

    it("says one timestep, not one timesteps", () => {
        const items = timestepItems({
            traces: [{ name: "r", len: 1, first: 3, last: 3, timesteps: [{ t: 3, state: "A" }] }],
            corrections: [],
            selected: null,
            states: [],
        });
        assert.equal(items[0]?.label, "r: 1 timestep, t=3");
    });
});

describe("parseTimestep", () => {
    it("takes a whole number within the trace", () => {
        assert.equal(parseTimestep(" 42 ", 0, 99), 42);
        assert.equal(parseTimestep("0", 0, 99), 0);
    });
    it("says what is wrong otherwise", () => {
        assert.equal(parseTimestep("4.5", 0, 99), "a timestep is a whole number from 0 to 99");
        assert.equal(parseTimestep("", 0, 99), "a timestep is a whole number from 0 to 99");
        assert.equal(parseTimestep("-1", 0, 99), "a timestep is a whole number from 0 to 99");
        assert.equal(parseTimestep("100", 0, 99), "the trace runs from t=0 to t=99");
    });
});

describe("stateItems", () => {
    it("lists the machine's states and marks the recorded one", () => {
        assert.deepEqual(stateItems(FIG3.states, "GOTO"), [
            { label: "START", description: "" },
            { label: "GOTO", description: "the state recorded here" },
            { label: "KICK", description: "" },
            { label: "END", description: "" },
        ]);
    });
});

describe("correctionChoices", () => {
    it("offers each state, then each state it should not have gone to, the recorded one first", () => {
        const choices = correctionChoices(["START", "GOTO", "KICK"], "GOTO");
        assert.deepEqual(
            choices.map((c) => `${c.label}: ${c.description}`),
            [
                "START: ",
                "GOTO: the state recorded here",
                "KICK: ",
                "not GOTO: should not have been the state recorded here",
                "not START: any state but this one",
                "not KICK: any state but this one",
            ],
        );
        assert.deepEqual(correctionArguments("file:///m.rsm", choices[2]), { uri: "file:///m.rsm", expect: "KICK" });
        assert.deepEqual(correctionArguments("file:///m.rsm", choices[3]), {
            uri: "file:///m.rsm",
            expect: "GOTO",
            expectNot: true,
        });
    });
});

describe("expectation", () => {
    it("says what a correction expects, as the server does", () => {
        assert.equal(expectation({ expect: "KICK" }), "KICK");
        assert.equal(expectation({ expect_not: ["KICK"] }), "not KICK");
        assert.equal(expectation({ expect_not: ["KICK", "GOTO", "END"] }), "neither KICK, GOTO nor END");
    });
    it("in the picker's rows", () => {
        const listing: TimestepListing = {
            ...FIG3,
            corrections: [{ trace: "run1", t: 5, expect_not: ["GOTO"], state: "GOTO", note: null }],
        };
        const row = timestepItems(listing).find((i) => i.kind === "timestep");
        assert.equal(row?.kind === "timestep" ? row.description : "", "recorded GOTO, expected not GOTO (selected)");
    });
});

describe("keepEnds and keepArguments", () => {
    it("end a stretch at the trace's end or at a timestep from the selected one on", () => {
        const ends = keepEnds(FIG3, { trace: "run1", t: 5 });
        assert.deepEqual(
            ends.map((e) => `${e.label} (${e.description})`),
            ["run1: to its last timestep (from t=5)", "run1 t=5–5 (to GOTO)", "run1 t=5–6 (to KICK)"],
        );
        assert.deepEqual(ends.map((e) => (e.row === "end" ? e.to : "ask")), [undefined, 5, 6]);
        assert.deepEqual(keepEnds(FIG3, { trace: "other", t: 0 }), []);
    });
    it("ask for the end of a trace too long to list", () => {
        const long: TimestepListing = {
            ...FIG3,
            traces: [{ name: "game3", len: 90_000, first: 0, last: 89_999, timesteps: null }],
        };
        const ends = keepEnds(long, { trace: "game3", t: 10 });
        assert.deepEqual(ends[1], {
            row: "ask",
            label: "game3: enter the last timestep…",
            description: "t=10–89999",
            first: 10,
            last: 89_999,
        });
    });
    it("leave out the ends the server takes as the trace's", () => {
        assert.deepEqual(keepArguments("u", "run1", 5, 6), { uri: "u", trace: "run1", from: 5, to: 6 });
        assert.deepEqual(keepArguments("u", "run1", 5, undefined), { uri: "u", trace: "run1", from: 5 });
        assert.deepEqual(keepArguments("u", "run1", undefined, undefined), { uri: "u", trace: "run1" });
    });
});

describe("the status bar", () => {
    it("shows trace:t and the recorded state", () => {
        const status = { trace: "run1", t: 5, state: "GOTO", summary: "run1 t=5: GOTO → GOTO, expected KICK ✗" };
        assert.equal(statusText(status), "$(debug-stackframe) run1:5 GOTO");
        assert.equal(statusTooltip(status), "run1 t=5: GOTO → GOTO, expected KICK ✗\nClick to select another trace timestep");
    });
    it("says when nothing is selected", () => {
        assert.equal(statusText(null), "$(debug-stackframe) SRTR: no timestep");
        assert.equal(statusText({ trace: null, t: null, state: null, summary: null }), "$(debug-stackframe) SRTR: no timestep");
        assert.equal(statusTooltip(null), "No trace timestep is selected\nClick to select another trace timestep");
    });
    it("leaves out an unknown state", () => {
        assert.equal(statusText({ trace: "run1", t: 2, state: null, summary: null }), "$(debug-stackframe) run1:2");
    });
});

describe("rewriteLensCommand", () => {
    it("opens the quick pick from the lens over transition", () => {
        const lens = {
            title: "run1 t=5: GOTO → GOTO, expected KICK ✗",
            command: "srtr.selectTimestep",
            arguments: [{ uri: "file:///m.rsm", trace: "run1", t: 5 }],
        };
        assert.deepEqual(rewriteLensCommand(lens), { ...lens, command: "srtr.pickTimestep" });
    });
    it("selects the correction from a lens in srtr.toml", () => {
        const lens = {
            title: "run1 t=5: GOTO → GOTO, expected KICK ✗ (selected)",
            command: "srtr.selectTimestep",
            arguments: [{ project: "/p/srtr.toml", trace: "run1", t: 5 }],
        };
        assert.deepEqual(rewriteLensCommand(lens), { ...lens, command: "srtr.selectCorrection" });
    });
    it("leaves other commands alone", () => {
        const other = { title: "x", command: "editor.action.showReferences", arguments: [1] };
        assert.equal(rewriteLensCommand(other), other);
        const bare = { title: "y", command: "srtr.selectTimestep" };
        assert.equal(rewriteLensCommand(bare), bare);
    });
});

describe("findProjectFile", () => {
    it("walks up from the machine's folder", () => {
        const files = new Set(["/work/proj/srtr.toml"]);
        assert.equal(findProjectFile("/work/proj/machines/a.rsm", (p) => files.has(p)), "/work/proj/srtr.toml");
        assert.equal(findProjectFile("/work/other/a.rsm", (p) => files.has(p)), undefined);
    });
});
