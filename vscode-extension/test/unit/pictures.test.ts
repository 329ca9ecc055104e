// The picture pages (their policy, what they escape), what a click in one
// means, on the states srtr.stateGraph answers for samples/fig3, and their
// captions.
import assert from "node:assert/strict";
import { describe, it } from "node:test";

import type { GraphState } from "../../src/lsp_ext";
import {
    clickedState,
    clickedStep,
    contentSecurityPolicy,
    escapeHtml,
    graphCaption,
    makeNonce,
    pageHtml,
    parseMessage,
    timelineCaption,
} from "../../src/pictures";

function state(name: string, character: number): GraphState {
    return {
        name,
        range: { start: { line: 2, character }, end: { line: 2, character: character + name.length } },
        start: name === "START",
        final: name === "END",
        unreachable: false,
    };
}

/** `states START, GOTO, KICK, END;` on line 3 of samples/fig3/attacker.rsm. */
const FIG3 = [state("START", 9), state("GOTO", 16), state("KICK", 22), state("END", 28)];

const SVG = '<svg xmlns="http://www.w3.org/2000/svg"><g class="srtr-state" data-state="KICK"><rect/></g><text>KICK</text></svg>';

describe("pageHtml", () => {
    it("allows nothing remote and only the script with its nonce", () => {
        assert.equal(
            contentSecurityPolicy("abc"),
            "default-src 'none'; style-src 'unsafe-inline'; script-src 'nonce-abc'; img-src data:",
        );
        const html = pageHtml({ nonce: "abc", title: "State Graph: attacker.rsm", picture: { svg: SVG } });
        assert.match(html, /<meta http-equiv="Content-Security-Policy" content="default-src 'none'; style-src 'unsafe-inline'; script-src 'nonce-abc'; img-src data:">/);
        assert.equal(html.match(/<script/g)?.length, 1);
        assert.match(html, /<script nonce="abc">/);
        assert.doesNotMatch(html, /(src|href)="https?:/);
    });

    it("puts the server's SVG in as markup", () => {
        const html = pageHtml({ nonce: "n", title: "t", picture: { svg: SVG } });
        assert.ok(html.includes(`<div class="picture">${SVG}</div>`));
        assert.ok(pageHtml({ nonce: "n", title: "t", picture: { svg: SVG }, fit: true }).includes(`<div class="picture fit">${SVG}</div>`));
    });

    it("escapes the title, caption, error and buttons", () => {
        const html = pageHtml({
            nonce: "n",
            title: 'Timeline: <a "b">.rsm',
            caption: "x < y & z",
            picture: { error: "unknown state `<KICKX>`" },
            buttons: [{ action: "toggleRepaired", label: "Before & after", pressed: true }],
        });
        assert.ok(html.includes("<title>Timeline: &lt;a &quot;b&quot;&gt;.rsm</title>"));
        assert.ok(html.includes('<p class="caption">x &lt; y &amp; z</p>'));
        assert.ok(html.includes('<p class="error" role="alert">unknown state `&lt;KICKX&gt;`</p>'));
        assert.ok(html.includes('<button type="button" data-action="toggleRepaired" aria-pressed="true">Before &amp; after</button>'));
        assert.doesNotMatch(html, /class="picture"/);
    });

    it("marks the selected timestep, and only a whole number", () => {
        const html = pageHtml({ nonce: "n", title: "t", picture: { svg: SVG }, selectedStep: 5 });
        assert.ok(html.includes('.srtr-step[data-t="5"] > rect'));
        assert.ok(html.includes('<div class="picture" data-selected-t="5">'));
        assert.doesNotMatch(pageHtml({ nonce: "n", title: "t", picture: { svg: SVG }, selectedStep: 1.5 }), /data-t="/);
    });

    it("makes a fresh nonce each time, safe in an attribute", () => {
        const a = makeNonce();
        assert.notEqual(a, makeNonce());
        assert.match(a, /^[A-Za-z0-9+/=]{24}$/);
        assert.equal(escapeHtml(a), a);
    });
});

describe("parseMessage", () => {
    it("keeps clicks and the toggle, drops anything else", () => {
        assert.deepEqual(parseMessage({ type: "click", state: "KICK", t: null, text: 7 }), { type: "click", state: "KICK", t: null, text: null });
        assert.deepEqual(parseMessage({ type: "action", action: "toggleRepaired" }), { type: "action", action: "toggleRepaired" });
        assert.equal(parseMessage({ type: "action", action: "rm -rf" }), undefined);
        assert.equal(parseMessage("click"), undefined);
        assert.equal(parseMessage(null), undefined);
    });
});

describe("clickedState", () => {
    const click = (state: string | null, text: string | null) => ({ type: "click" as const, state, t: null, text });

    it("takes the box's data-state", () => {
        assert.equal(clickedState(click("KICK", null), FIG3)?.range.start.character, 22);
    });

    it("matches a label's text, markers off", () => {
        assert.equal(clickedState(click(null, "KICK"), FIG3)?.name, "KICK");
        assert.equal(clickedState(click(null, "▶ START"), FIG3)?.name, "START");
    });

    it("finds nothing on an edge's label or an unknown name", () => {
        assert.equal(clickedState(click(null, "timeInKick > kickTimeout"), FIG3), undefined);
        assert.equal(clickedState(click("KICKX", null), FIG3), undefined);
        assert.equal(clickedState(click(null, null), FIG3), undefined);
    });
});

describe("clickedStep", () => {
    it("reads a column's data-t", () => {
        assert.equal(clickedStep({ type: "click", state: null, t: "2", text: null }), 2);
        assert.equal(clickedStep({ type: "click", state: null, t: "-1", text: null }), undefined);
        assert.equal(clickedStep({ type: "click", state: "GOTO", t: null, text: "GOTO" }), undefined);
    });
});

describe("timelineCaption", () => {
    it("says what the repair changes", () => {
        assert.equal(timelineCaption("run1", [], null), "Trace run1: the state each timestep returns");
        assert.equal(
            timelineCaption("run1", [5, 6, 7, 8], "repaired"),
            "Trace run1, before and after the repair (repaired): it changes 4 timesteps (t=5, 6, 7, 8)",
        );
        assert.equal(timelineCaption("run1", [], "unchanged"), "Trace run1, before and after the repair (unchanged): it changes no timestep");
    });
});

describe("graphCaption", () => {
    it("names the trace drawn, or says why none is", () => {
        assert.equal(graphCaption("run1"), "Trace run1 drawn: the states it visited, the transitions it took and its corrections");
        assert.equal(graphCaption(null), "No trace drawn: select a timestep to draw the path of its trace");
        assert.equal(
            graphCaption(null, "trace run1: cannot read traces/run1.jsonl"),
            "No trace drawn (trace run1: cannot read traces/run1.jsonl)",
        );
    });
});
