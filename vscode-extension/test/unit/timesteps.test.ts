// The quick pick rows built from a `srtr.listTimesteps` answer, the status
// bar's text, and the rewriting of the server's lens commands.
import assert from "node:assert/strict";
import { describe, it } from "node:test";

import type { TimestepListing } from "../../src/lsp_ext";
import { findProjectFile } from "../../src/project";
import {
    parseTimestep,
    rewriteLensCommand,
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
