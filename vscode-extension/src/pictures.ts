// The pictures the server draws (`srtr.stateGraph`, `srtr.timeline`) as
// webview pages, and what a click in one means. Pure: no VS Code here, so the
// unit tests run in plain Node; picture_panels.ts owns the panels.
//
// The SVG is markup from the extension's own server and goes in as it is.
// The page's Content-Security-Policy loads nothing remote and runs only the
// script carrying this page's nonce, so a `<script>` or an `on…` attribute
// inside an SVG would not run. Everything else put into the page (titles,
// captions, error messages, button labels) is escaped.

import { randomBytes } from "node:crypto";

import type { GraphState } from "./lsp_ext";

/** A fresh nonce for one page's script. */
export function makeNonce(): string {
    return randomBytes(18).toString("base64");
}

/** The page's policy: nothing remote, inline styles (the SVGs have `<style>`), one nonce'd script. */
export function contentSecurityPolicy(nonce: string): string {
    return ["default-src 'none'", "style-src 'unsafe-inline'", `script-src 'nonce-${nonce}'`, "img-src data:"].join("; ");
}

/** Text as HTML, safe in element content and in attributes (every one here is double-quoted). */
export function escapeHtml(text: string): string {
    return text
        .replace(/&/g, "&amp;")
        .replace(/</g, "&lt;")
        .replace(/>/g, "&gt;")
        .replace(/"/g, "&quot;");
}

/** What a page's buttons ask the extension to do. */
export type Action = "toggleRepaired";

export interface Button {
    action: Action;
    label: string;
    pressed: boolean;
}

export interface Page {
    nonce: string;
    title: string;
    /** The server's SVG, or why there is none (the server's error message). */
    picture: { svg: string } | { error: string };
    /** A line under the title: the trace, the repair's outcome. */
    caption?: string;
    buttons?: Button[];
    /** The selected timestep, marked in a timeline. */
    selectedStep?: number;
    /** Scale the picture down to the panel's width (a graph) rather than scroll (a long timeline). */
    fit?: boolean;
}

/**
 * The webview's script: a click on a button posts its action; a click in the
 * picture posts what was under the pointer — the nearest `data-state`, the
 * nearest `data-t` and the first line of the nearest `<text>` — for the
 * extension to make sense of (clickedState, clickedStep). A state's label is
 * its name on the first line (a `<tspan>` each), then "(unreachable)" or,
 * with a trace drawn, "8 visits".
 */
const SCRIPT = `
const vscode = acquireVsCodeApi();
document.addEventListener("click", (event) => {
    const target = event.target;
    if (!(target instanceof Element)) return;
    const button = target.closest("button[data-action]");
    if (button) {
        vscode.postMessage({ type: "action", action: button.getAttribute("data-action") });
        return;
    }
    if (!target.closest(".picture")) return;
    const state = target.closest("[data-state]");
    const step = target.closest("[data-t]");
    const text = target.closest("text");
    const line = text ? text.querySelector("tspan") ?? text : null;
    vscode.postMessage({
        type: "click",
        state: state ? state.getAttribute("data-state") : null,
        t: step ? step.getAttribute("data-t") : null,
        text: line ? line.textContent : null,
    });
});
`;

const STYLE = `
body { color: var(--vscode-foreground); font-family: var(--vscode-font-family); padding: 8px 12px; }
h1 { font-size: 1.1em; font-weight: 600; margin: 0 0 4px; }
.caption { opacity: 0.8; margin: 0 0 8px; }
.toolbar { margin: 0 0 8px; }
button { color: var(--vscode-button-secondaryForeground); background: var(--vscode-button-secondaryBackground);
    border: 1px solid var(--vscode-button-border, transparent); padding: 3px 10px; cursor: pointer; }
button[aria-pressed="true"] { color: var(--vscode-button-foreground); background: var(--vscode-button-background); }
.picture { display: inline-block; padding: 8px; }
.picture svg { display: block; }
.picture.fit { display: block; }
.picture.fit svg { max-width: 100%; height: auto; }
.picture .srtr-state, .picture .srtr-state + text, .picture .srtr-step { cursor: pointer; }
.picture .srtr-state:hover rect { stroke: var(--vscode-focusBorder, #1f6feb); stroke-width: 2.5; }
.picture .srtr-step:hover > rect { fill: rgba(31, 111, 235, 0.08); }
.error { color: var(--vscode-errorForeground); white-space: pre-wrap; }
`;

/** The rule that marks the selected column of a timeline (a whole number, or nothing). */
function selectedStyle(t: number | undefined): string {
    if (!isStep(t)) return "";
    return `.picture .srtr-step[data-t="${t}"] > rect { fill: rgba(31, 111, 235, 0.18); }\n`;
}

function isStep(t: number | undefined): t is number {
    return t !== undefined && Number.isSafeInteger(t) && t >= 0;
}

function buttonHtml(button: Button): string {
    return `<button type="button" data-action="${escapeHtml(button.action)}" aria-pressed="${button.pressed}">${escapeHtml(button.label)}</button>`;
}

/** The whole page of one picture. */
export function pageHtml(page: Page): string {
    const nonce = escapeHtml(page.nonce);
    const buttons = page.buttons?.length ? `<div class="toolbar">${page.buttons.map(buttonHtml).join(" ")}</div>` : "";
    const caption = page.caption ? `<p class="caption">${escapeHtml(page.caption)}</p>` : "";
    const body =
        "svg" in page.picture
            ? `<div class="picture${page.fit ? " fit" : ""}"${isStep(page.selectedStep) ? ` data-selected-t="${page.selectedStep}"` : ""}>${page.picture.svg}</div>`
            : `<p class="error" role="alert">${escapeHtml(page.picture.error)}</p>`;
    return `<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="UTF-8">
<meta http-equiv="Content-Security-Policy" content="${escapeHtml(contentSecurityPolicy(page.nonce))}">
<meta name="viewport" content="width=device-width, initial-scale=1.0">
<title>${escapeHtml(page.title)}</title>
<style>${STYLE}${selectedStyle(page.selectedStep)}</style>
</head>
<body>
<h1>${escapeHtml(page.title)}</h1>
${caption}${buttons}${body}
<script nonce="${nonce}">${SCRIPT}</script>
</body>
</html>
`;
}

/** What the page's script posts. */
export type PageMessage =
    | { type: "action"; action: Action }
    | { type: "click"; state: string | null; t: string | null; text: string | null };

function stringOrNull(value: unknown): string | null {
    return typeof value === "string" ? value : null;
}

/** A message from the page, checked: anything else is dropped. */
export function parseMessage(message: unknown): PageMessage | undefined {
    if (typeof message !== "object" || message === null) return undefined;
    const m = message as Record<string, unknown>;
    if (m.type === "action" && m.action === "toggleRepaired") return { type: "action", action: m.action };
    if (m.type === "click") return { type: "click", state: stringOrNull(m.state), t: stringOrNull(m.t), text: stringOrNull(m.text) };
    return undefined;
}

/**
 * The state a click in the graph is on: the box's `data-state`, else the
 * label's text ("▶ START" for the start state) with its markers taken off.
 */
export function clickedState(message: PageMessage, states: GraphState[]): GraphState | undefined {
    if (message.type !== "click") return undefined;
    const byName = (name: string | null): GraphState | undefined =>
        name === null ? undefined : states.find((s) => s.name === name);
    const label = message.text?.replace(/^[^\p{L}\p{N}_]+|[^\p{L}\p{N}_]+$/gu, "") ?? null;
    return byName(message.state) ?? byName(label);
}

/** The timestep a click in a timeline is on. */
export function clickedStep(message: PageMessage): number | undefined {
    if (message.type !== "click" || message.t === null || !/^\d+$/.test(message.t)) return undefined;
    const t = Number(message.t);
    return Number.isSafeInteger(t) ? t : undefined;
}

/** The timeline's caption: the trace, and after a repair what it changed. */
export function timelineCaption(trace: string, changed: number[], status: string | null): string {
    if (status === null) return `Trace ${trace}: the state each timestep returns`;
    const n = changed.length;
    const changes = n === 0 ? "changes no timestep" : `changes ${n} timestep${n === 1 ? "" : "s"} (t=${changed.join(", ")})`;
    return `Trace ${trace}, before and after the repair (${status}): it ${changes}`;
}

/**
 * The state graph's caption: which trace's path is drawn over it (the
 * selected timestep's), or why none is.
 */
export function graphCaption(trace: string | null, notDrawn?: string): string {
    if (trace !== null) return `Trace ${trace} drawn: the states it visited, the transitions it took and its corrections`;
    if (notDrawn !== undefined) return `No trace drawn (${notDrawn})`;
    return "No trace drawn: select a timestep to draw the path of its trace";
}
