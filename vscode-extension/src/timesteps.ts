// What the user picks from and what the status bar says, built from the
// server's answers (lsp_ext.ts). Pure: no VS Code here, so the unit tests run
// in plain Node; commands.ts turns these into quick pick items.

import type {
    AddCorrectionArguments,
    AddKeepArguments,
    CorrectionListing,
    SelectionStatus,
    TimestepListing,
    Timestep,
} from "./lsp_ext";
import { SELECT_TIMESTEP } from "./lsp_ext";

/** A row of the "Select Trace Timestep" quick pick. */
export type PickItem =
    | { kind: "separator"; label: string }
    | {
          kind: "timestep";
          label: string;
          description: string;
          detail?: string;
          target: Timestep;
          selected: boolean;
      }
    | {
          /** A trace too long to list: ask for t. */
          kind: "ask";
          label: string;
          description: string;
          trace: string;
          first: number;
          last: number;
      };

/** "run1 t=5": the server's way of naming a moment (lenses, hovers). */
export function momentLabel(trace: string, t: number): string {
    return `${trace} t=${t}`;
}

function isSelected(selected: Timestep | null, trace: string, t: number): boolean {
    return selected !== null && selected.trace === trace && selected.t === t;
}

function range(first: number | null, last: number | null): string {
    return first === null || last === null ? "" : first === last ? `t=${first}` : `t=${first}–${last}`;
}

/** " at 12.350 s": a ROS 2 recording's tick time, or nothing. */
function seconds(time: number | undefined): string {
    return time === undefined ? "" : ` at ${time.toFixed(3)} s`;
}

function plural(n: number, one: string): string {
    return `${n} ${one}${n === 1 ? "" : "s"}`;
}

/** What a correction expects, as the server says it: `KICK`, `not KICK`, `neither KICK nor GOTO`. */
export function expectation(c: Pick<CorrectionListing, "expect" | "expect_not">): string {
    const not = c.expect_not ?? [];
    if (not.length === 1) return `not ${not[0]}`;
    if (not.length > 1) return `neither ${not.slice(0, -1).join(", ")} nor ${not[not.length - 1]}`;
    return c.expect ?? "?";
}

/** Corrections first, then every trace's timesteps with the recorded state. */
export function timestepItems(listing: TimestepListing): PickItem[] {
    const items: PickItem[] = [];
    if (listing.corrections.length > 0) {
        items.push({ kind: "separator", label: "Corrections" });
        for (const c of listing.corrections) {
            // A `time` past the recording names no tick: its diagnostic says so.
            if (c.t === null) continue;
            const recorded = c.state ?? "no such timestep";
            const selected = isSelected(listing.selected, c.trace, c.t);
            const time = c.time === undefined ? "" : `, time ${c.time} s`;
            items.push({
                kind: "timestep",
                label: momentLabel(c.trace, c.t),
                description: `recorded ${recorded}, expected ${expectation(c)}${time}${selected ? " (selected)" : ""}`,
                ...(c.note ? { detail: c.note } : {}),
                target: { trace: c.trace, t: c.t },
                selected,
            });
        }
    }
    for (const trace of listing.traces) {
        const span = range(trace.first, trace.last);
        items.push({
            kind: "separator",
            label: `${trace.name}: ${plural(trace.len, "timestep")}${span ? `, ${span}` : ""}`,
        });
        if (trace.timesteps === null) {
            if (trace.first !== null && trace.last !== null) {
                items.push({
                    kind: "ask",
                    label: `${trace.name}: enter a timestep…`,
                    description: `too long to list; ${span}`,
                    trace: trace.name,
                    first: trace.first,
                    last: trace.last,
                });
            }
            continue;
        }
        for (const step of trace.timesteps) {
            const selected = isSelected(listing.selected, trace.name, step.t);
            items.push({
                kind: "timestep",
                label: momentLabel(trace.name, step.t),
                description: `${step.state}${seconds(step.time)}${selected ? " (selected)" : ""}`,
                target: { trace: trace.name, t: step.t },
                selected,
            });
        }
    }
    return items;
}

/** The value of the input box for a long trace's t, or why it is wrong. */
export function parseTimestep(input: string, first: number, last: number): number | string {
    const text = input.trim();
    if (!/^\d+$/.test(text)) return `a timestep is a whole number from ${first} to ${last}`;
    const t = Number(text);
    if (t < first || t > last) return `the trace runs from t=${first} to t=${last}`;
    return t;
}

/** The rows of "Add Correction at Selected Timestep": the machine's states. */
export function stateItems(
    states: string[],
    recorded: string | null,
): { label: string; description: string }[] {
    return states.map((state) => ({
        label: state,
        description: state === recorded ? "the state recorded here" : "",
    }));
}

/** A row of "Add Correction at Selected Timestep", with the server command's arguments. */
export interface CorrectionChoice {
    label: string;
    description: string;
    expect: string;
    expectNot: boolean;
}

/**
 * The rows of "Add Correction at Selected Timestep": "it should have gone to
 * S" for each state, then "it should not have gone to S" (`expect_not`),
 * the recorded state first among those: what the user most often means.
 */
export function correctionChoices(states: string[], recorded: string | null): CorrectionChoice[] {
    const should = stateItems(states, recorded).map((item) => ({ ...item, expect: item.label, expectNot: false }));
    const order = [...states].sort((a, b) => Number(b === recorded) - Number(a === recorded));
    const shouldNot = order.map((state) => ({
        label: `not ${state}`,
        description: state === recorded ? "should not have been the state recorded here" : "any state but this one",
        expect: state,
        expectNot: true,
    }));
    return [...should, ...shouldNot];
}

/** `srtr.addCorrection`'s argument object for a choice. */
export function correctionArguments(uri: string, choice: CorrectionChoice): AddCorrectionArguments {
    return choice.expectNot ? { uri, expect: choice.expect, expectNot: true } : { uri, expect: choice.expect };
}

/**
 * A row of "Keep This Stretch": where the stretch from the selected
 * timestep ends (`row`, not `kind`: a quick pick item's `kind` is VS Code's).
 */
export type KeepEnd =
    | { row: "end"; label: string; description: string; to: number | undefined }
    | { row: "ask"; label: string; description: string; first: number; last: number };

/**
 * Where a stretch kept from `from` may end: the trace's last timestep, or
 * any listed timestep at or after `from`; for a trace too long to list, one
 * row asking for t. The whole trace is the first row.
 */
export function keepEnds(listing: TimestepListing, from: Timestep): KeepEnd[] {
    const trace = listing.traces.find((tr) => tr.name === from.trace);
    if (!trace) return [];
    const rows: KeepEnd[] = [
        { row: "end", label: `${from.trace}: to its last timestep`, description: `from t=${from.t}`, to: undefined },
    ];
    if (trace.timesteps === null) {
        if (trace.last !== null) {
            rows.push({ row: "ask", label: `${from.trace}: enter the last timestep…`, description: range(from.t, trace.last), first: from.t, last: trace.last });
        }
        return rows;
    }
    for (const step of trace.timesteps) {
        if (step.t < from.t) continue;
        rows.push({ row: "end", label: `${momentLabel(from.trace, from.t)}–${step.t}`, description: `to ${step.state}${seconds(step.time)}`, to: step.t });
    }
    return rows;
}

/** `srtr.addKeep`'s argument object: `to` left out for the trace's end, `from` for its start. */
export function keepArguments(uri: string, trace: string, from: number | undefined, to: number | undefined): AddKeepArguments {
    return { uri, trace, ...(from === undefined ? {} : { from }), ...(to === undefined ? {} : { to }) };
}

/** The status bar item's text: `trace:t state`, with an icon. */
export function statusText(status: SelectionStatus | null): string {
    if (!status || status.trace === null || status.t === null) return "$(debug-stackframe) SRTR: no timestep";
    return `$(debug-stackframe) ${status.trace}:${status.t}${status.state ? ` ${status.state}` : ""}`;
}

/** Its tooltip: the server's summary of the moment. */
export function statusTooltip(status: SelectionStatus | null): string {
    const summary = status?.summary ?? "No trace timestep is selected";
    return `${summary}\nClick to select another trace timestep`;
}

/** A command as it travels in a code lens. */
export interface LensCommand {
    title: string;
    command: string;
    arguments?: unknown[];
}

/** The client-side commands that the server's lenses are rewritten to. */
export const PICK_TIMESTEP = "srtr.pickTimestep";
export const SELECT_CORRECTION = "srtr.selectCorrection";

/**
 * The server's lenses run `srtr.selectTimestep`. Over `transition` (argument
 * `{uri, trace, t}`) clicking should let the user choose, so it opens the
 * quick pick; over a correction in srtr.toml (`{project, trace, t}`) it
 * selects that correction and updates the status bar. Both are client-side
 * commands, because the language client registers the server's own ids.
 */
export function rewriteLensCommand<C extends LensCommand>(command: C): C {
    if (command.command !== SELECT_TIMESTEP) return command;
    const argument = command.arguments?.[0];
    if (typeof argument !== "object" || argument === null) return command;
    if ("uri" in argument) return { ...command, command: PICK_TIMESTEP, arguments: [argument] };
    if ("project" in argument) return { ...command, command: SELECT_CORRECTION, arguments: [argument] };
    return command;
}
