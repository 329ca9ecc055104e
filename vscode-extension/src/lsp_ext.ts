// The server's `workspace/executeCommand` commands: their names, arguments
// and answers, mirroring lsp/src/capabilities.rs and
// lsp/src/handlers/command.rs (and command/state_graph.rs, command/timeline.rs). Types only, so the pure modules can use them.

export const SELECT_TIMESTEP = "srtr.selectTimestep";
export const LIST_TIMESTEPS = "srtr.listTimesteps";
export const SHOW_RESIDUAL = "srtr.showResidual";
export const REPAIR = "srtr.repair";
export const ADD_CORRECTION = "srtr.addCorrection";
export const ADD_KEEP = "srtr.addKeep";
export const STATE_GRAPH = "srtr.stateGraph";
export const TIMELINE = "srtr.timeline";
export const GENERATE_CODE = "srtr.generateCode";

/** A trace timestep: what `srtr.selectTimestep` selects. */
export interface Timestep {
    trace: string;
    t: number;
}

/** `srtr.selectTimestep {uri, trace?, t?}`: the selection after the command. */
export interface SelectionStatus {
    trace: string | null;
    t: number | null;
    /** The state recorded in the trace there. */
    state: string | null;
    /** "run1 t=5: GOTO → GOTO, expected KICK ✗" */
    summary: string | null;
}

/** One trace of `srtr.listTimesteps`. */
export interface TraceListing {
    name: string;
    len: number;
    first: number | null;
    last: number | null;
    /**
     * Every timestep with its recorded state (and, for a ROS 2 recording, its
     * time in seconds since the recording's first message); null when the
     * trace is too long to list.
     */
    timesteps: { t: number; state: string; time?: number }[] | null;
}

/** One correction of the project, with the state recorded at its timestep. */
export interface CorrectionListing {
    trace: string;
    /** Null when the correction's `time` names no tick of its recording. */
    t: number | null;
    /** The correction's `time`, when it names one rather than a `t`. */
    time?: number;
    /** The state it expects; absent with `expect_not`. */
    expect?: string;
    /** The states it rules out, instead of `expect` (SPEC §4.2). */
    expect_not?: string[];
    state: string | null;
    note: string | null;
}

/** `srtr.listTimesteps {uri}`. */
export interface TimestepListing {
    traces: TraceListing[];
    corrections: CorrectionListing[];
    selected: Timestep | null;
    /** The machine's states, in declaration order. */
    states: string[];
}

/** `srtr.showResidual {uri}`. */
export interface Residual {
    text: string;
    summary: string | null;
}

/** `srtr.repair {uri}`: the server applied (or tried to) the edit itself. */
export interface RepairResult {
    applied: boolean;
    summary: string;
}

/**
 * `srtr.generateCode {uri}` or `{project}`: the server writes the files of the
 * project's `[codegen]` through `workspace/applyEdit`. `files` are the URIs
 * the edit wrote (empty when every file was up to date), for the client to
 * save: `codegen-stale` compares the files on disk.
 */
export interface GenerateResult {
    applied: boolean;
    summary: string;
    files: string[];
}

/** `srtr.addCorrection {uri, expect, expectNot?, trace?, t?}`. */
export interface AddCorrectionArguments {
    uri: string;
    /** The state it should have returned, or with `expectNot` the one it should not have. */
    expect: string;
    expectNot?: boolean;
}

/** Its answer; `srtr.addKeep`'s too. */
export interface AddCorrectionResult {
    applied: boolean;
}

/** `srtr.addKeep {uri, trace?, from?, to?}`: keep what a stretch of a trace did (`[[keep]]`). */
export interface AddKeepArguments {
    uri: string;
    trace: string;
    /** The first and last timestep kept; the trace's ends when absent. */
    from?: number;
    to?: number;
}

/** An LSP range: 0-based lines and UTF-16 characters. */
export interface LspRange {
    start: { line: number; character: number };
    end: { line: number; character: number };
}

/** One state of `srtr.stateGraph`: where its name is declared. */
export interface GraphState {
    name: string;
    range: LspRange;
    start: boolean;
    final: boolean;
    unreachable: boolean;
}

/**
 * `srtr.stateGraph {uri, trace?}`. In `svg` each state is a
 * `<g class="srtr-state" data-state="NAME">` holding its box and its name (a
 * `<text>`); edges are `<g class="srtr-edge" data-from data-to>` holding the
 * line, the arrowhead and the label, corrections `<g class="srtr-correction"
 * data-t data-from data-to>`. Colours come from the theme's CSS variables.
 */
export interface StateGraph {
    svg: string;
    mermaid: string;
    dot: string;
    states: GraphState[];
    trace: string | null;
}

/**
 * `srtr.timeline {uri, trace?, repaired?}`. In `svg` each column is a
 * `<g class="srtr-step[ changed]" data-t="T">`.
 */
export interface Timeline {
    svg: string;
    trace: string;
    elements: number;
    /** The timesteps whose returned state the repair changes (with `repaired`). */
    changed: number[];
    /** The repair's outcome ("repaired", "unchanged", ...) with `repaired`, else null. */
    status: string | null;
}
