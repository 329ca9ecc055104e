// "SRTR: Show State Graph" and "SRTR: Show Timeline": webview panels beside
// the machine showing the server's SVG (`srtr.stateGraph`, `srtr.timeline`),
// one per machine and kind. Both follow the selected timestep: the graph
// draws the path its trace took, the timeline marks it. They redraw on
// edits (debounced), saves and a new selection; a click on a state reveals
// its declaration, a click on a column selects that timestep. The pages
// themselves are built in pictures.ts; nothing here parses SVG.

import * as vscode from "vscode";

import type { Ctx } from "./ctx";
import * as ext from "./lsp_ext";
import {
    clickedState,
    clickedStep,
    graphCaption,
    makeNonce,
    pageHtml,
    parseMessage,
    timelineCaption,
    type Button,
    type Page,
    type PageMessage,
} from "./pictures";

export type PictureKind = "graph" | "timeline";

/** How long a burst of edits waits before the picture is asked for again. */
const EDIT_DELAY_MS = 300;

function fileName(machine: vscode.Uri): string {
    return machine.path.split("/").pop() ?? machine.toString();
}

function errorMessage(error: unknown): string {
    return error instanceof Error ? error.message : String(error);
}

/** One panel: a machine's graph or timeline. */
class PicturePanel {
    readonly panel: vscode.WebviewPanel;
    /** The states of the graph last drawn, for clicks. */
    private states: ext.GraphState[] = [];
    /** The trace of the timeline last drawn, for clicks. */
    private trace: string | undefined;
    /** Whether the timeline shows before and after a repair. */
    private repaired = false;
    /** Counts the redraws, so that an answer overtaken by a later one is dropped. */
    private generation = 0;
    private timer: NodeJS.Timeout | undefined;

    constructor(
        private readonly ctx: Ctx,
        readonly kind: PictureKind,
        readonly machine: vscode.Uri,
    ) {
        const title = kind === "graph" ? `State Graph: ${fileName(machine)}` : `Timeline: ${fileName(machine)}`;
        this.panel = vscode.window.createWebviewPanel(
            kind === "graph" ? "srtr.stateGraph" : "srtr.timeline",
            title,
            { viewColumn: vscode.ViewColumn.Beside, preserveFocus: true },
            { enableScripts: true, localResourceRoots: [] },
        );
        this.panel.webview.onDidReceiveMessage((message: unknown) => {
            const parsed = parseMessage(message);
            if (parsed) void this.onMessage(parsed);
        });
        this.panel.onDidDispose(() => {
            if (this.timer) clearTimeout(this.timer);
        });
    }

    /** A redraw after `delayMs`, once for a burst of reasons. */
    schedule(delayMs: number): void {
        if (this.timer) clearTimeout(this.timer);
        this.timer = setTimeout(() => {
            this.timer = undefined;
            void this.redraw();
        }, delayMs);
    }

    async redraw(): Promise<void> {
        const generation = ++this.generation;
        const page = await this.page();
        if (generation !== this.generation) return;
        this.panel.webview.html = pageHtml(page);
    }

    private async page(): Promise<Page> {
        const nonce = makeNonce();
        const title = this.panel.title;
        const uri = this.ctx.protocolUri(this.machine);
        const missing = "the server has no picture of this machine (is it open?)";
        try {
            if (this.kind === "graph") {
                const { graph, notDrawn } = await this.stateGraph(uri);
                if (!graph) return { nonce, title, picture: { error: missing } };
                this.states = graph.states;
                const caption = `${graphCaption(graph.trace, notDrawn)}. Click a state to go to its declaration`;
                return { nonce, title, picture: { svg: graph.svg }, fit: true, caption };
            }
            const timeline = await this.ctx.execute<ext.Timeline>(ext.TIMELINE, { uri, repaired: this.repaired });
            const buttons = this.buttons();
            if (!timeline) return { nonce, title, picture: { error: missing }, buttons };
            this.trace = timeline.trace;
            const selection = await this.ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, { uri });
            const selected = selection?.trace === timeline.trace && selection.t !== null ? selection.t : undefined;
            return {
                nonce,
                title,
                picture: { svg: timeline.svg },
                caption: `${timelineCaption(timeline.trace, timeline.changed, timeline.status)}. Click a timestep to select it`,
                buttons,
                ...(selected === undefined ? {} : { selectedStep: selected }),
            };
        } catch (error) {
            // A machine with errors: the server says so (a JSON-RPC error).
            return { nonce, title, picture: { error: errorMessage(error) }, buttons: this.buttons() };
        }
    }

    /**
     * The graph with the path of the selected timestep's trace drawn over
     * it. When that trace cannot be drawn (its file is unreadable, say) the
     * graph comes without it, and `notDrawn` says why.
     */
    private async stateGraph(uri: string): Promise<{ graph: ext.StateGraph | null; notDrawn?: string }> {
        const selection = await this.ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, { uri });
        const trace = selection?.trace ?? null;
        if (trace !== null) {
            try {
                return { graph: await this.ctx.execute<ext.StateGraph>(ext.STATE_GRAPH, { uri, trace }) };
            } catch (error) {
                const graph = await this.ctx.execute<ext.StateGraph>(ext.STATE_GRAPH, { uri });
                return { graph, notDrawn: `trace ${trace}: ${errorMessage(error)}` };
            }
        }
        return { graph: await this.ctx.execute<ext.StateGraph>(ext.STATE_GRAPH, { uri }) };
    }

    /** The timeline's toggle; the graph has none. */
    private buttons(): Button[] {
        if (this.kind !== "timeline") return [];
        return [{ action: "toggleRepaired", label: "Before and after repair", pressed: this.repaired }];
    }

    private async onMessage(message: PageMessage): Promise<void> {
        try {
            if (message.type === "action") {
                this.repaired = !this.repaired;
                await this.redraw();
            } else if (this.kind === "graph") {
                const state = clickedState(message, this.states);
                if (state) await this.revealDeclaration(state);
            } else {
                const t = clickedStep(message);
                if (t === undefined || this.trace === undefined) return;
                const status = await this.ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, {
                    uri: this.ctx.protocolUri(this.machine),
                    trace: this.trace,
                    t,
                });
                this.ctx.selectionChanged(status);
                this.schedule(0);
            }
        } catch (error) {
            void vscode.window.showErrorMessage(`SRTR: ${errorMessage(error)}`);
        }
    }

    /** Puts the machine's editor on the state's name where it is declared. */
    private async revealDeclaration(state: ext.GraphState): Promise<void> {
        const { start, end } = state.range;
        const range = new vscode.Range(start.line, start.character, end.line, end.character);
        const shown = vscode.window.visibleTextEditors.find((e) => e.document.uri.toString() === this.machine.toString());
        const document = shown?.document ?? (await vscode.workspace.openTextDocument(this.machine));
        const viewColumn = shown?.viewColumn ?? vscode.ViewColumn.One;
        const editor = await vscode.window.showTextDocument(document, { viewColumn, selection: range });
        editor.revealRange(range, vscode.TextEditorRevealType.InCenterIfOutsideViewport);
    }
}

/** The open picture panels, at most one per machine and kind. */
export class PicturePanels implements vscode.Disposable {
    private readonly panels = new Map<string, PicturePanel>();
    private readonly subscriptions: vscode.Disposable[];

    constructor(private readonly ctx: Ctx) {
        this.subscriptions = [
            vscode.workspace.onDidChangeTextDocument((event) => {
                if (event.contentChanges.length > 0) this.scheduleFor(event.document.uri, EDIT_DELAY_MS);
            }),
            vscode.workspace.onDidSaveTextDocument((document) => {
                // The project names the traces and corrections both pictures draw.
                if (document.uri.path.endsWith("/srtr.toml")) this.scheduleAll(0);
                else this.scheduleFor(document.uri, 0);
            }),
            // The graph draws the selected trace, the timeline marks the timestep.
            ctx.onDidChangeSelection(() => this.scheduleAll(0)),
        ];
    }

    private static key(kind: PictureKind, machine: vscode.Uri): string {
        return `${kind} ${machine.toString()}`;
    }

    /** Opens the machine's picture of `kind` beside it, or reveals the one open. */
    show(kind: PictureKind, machine: vscode.Uri): void {
        const key = PicturePanels.key(kind, machine);
        const open = this.panels.get(key);
        if (open) {
            open.panel.reveal(undefined, true);
            open.schedule(0);
            return;
        }
        const panel = new PicturePanel(this.ctx, kind, machine);
        this.panels.set(key, panel);
        panel.panel.onDidDispose(() => this.panels.delete(key));
        void panel.redraw();
    }

    /** The machine of the panel in front, if one is. */
    activeMachine(): vscode.Uri | undefined {
        for (const panel of this.panels.values()) if (panel.panel.active) return panel.machine;
        return undefined;
    }

    private scheduleFor(machine: vscode.Uri, delayMs: number): void {
        for (const kind of ["graph", "timeline"] as const) this.panels.get(PicturePanels.key(kind, machine))?.schedule(delayMs);
    }

    private scheduleAll(delayMs: number): void {
        for (const panel of this.panels.values()) panel.schedule(delayMs);
    }

    dispose(): void {
        const panels = [...this.panels.values()];
        this.panels.clear();
        for (const panel of panels) panel.panel.dispose();
        for (const s of this.subscriptions) s.dispose();
    }
}
