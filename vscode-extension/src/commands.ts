// The commands of the palette and of the lenses, one factory per command:
// each takes the Ctx and returns the handler VS Code runs. They call the
// server's commands (lsp_ext.ts) and show what comes back.

import * as fs from "node:fs";
import * as vscode from "vscode";
import { ErrorCodes, ResponseError } from "vscode-languageclient/node";

import type { Ctx } from "./ctx";
import * as ext from "./lsp_ext";
import { generateArgument, generateOutcome, refusalMessage } from "./generate";
import { findProjectFile } from "./project";
import { ResidualProvider } from "./residual";
import {
    correctionArguments,
    correctionChoices,
    keepArguments,
    keepEnds,
    parseTimestep,
    timestepItems,
    type KeepEnd,
    type PickItem,
} from "./timesteps";

export type Factory = (ctx: Ctx) => (...args: unknown[]) => Promise<void>;

/** An error of a command, shown to the user; the server's message when it sent one. */
function showError(what: string, error: unknown): void {
    const message = error instanceof Error ? error.message : String(error);
    void vscode.window.showErrorMessage(`SRTR: ${what}: ${message}`);
}

/** The machine of a command, or a message saying to open one. */
function machineOrSay(ctx: Ctx): vscode.Uri | undefined {
    const machine = ctx.machine();
    if (!machine) void vscode.window.showWarningMessage("SRTR: open a .rsm machine first");
    return machine;
}

interface TimestepQuickPickItem extends vscode.QuickPickItem {
    item?: PickItem;
}

function toQuickPick(item: PickItem): TimestepQuickPickItem {
    if (item.kind === "separator") return { label: item.label, kind: vscode.QuickPickItemKind.Separator };
    if (item.kind === "ask") return { label: item.label, description: item.description, item };
    return {
        label: item.label,
        description: item.description,
        ...(item.detail ? { detail: item.detail } : {}),
        item,
    };
}

/** Shows the quick pick and resolves to the chosen row (undefined if dismissed). */
function pick(items: PickItem[]): Promise<PickItem | undefined> {
    return new Promise((resolve) => {
        const quickPick = vscode.window.createQuickPick<TimestepQuickPickItem>();
        quickPick.title = "SRTR: Select Trace Timestep";
        quickPick.placeholder = "A correction, or a timestep of a trace (type to filter by trace, t or state)";
        quickPick.matchOnDescription = true;
        quickPick.items = items.map(toQuickPick);
        const selected = quickPick.items.find((q) => q.item?.kind === "timestep" && q.item.selected);
        if (selected) quickPick.activeItems = [selected];
        let chosen: PickItem | undefined;
        quickPick.onDidAccept(() => {
            chosen = quickPick.selectedItems[0]?.item;
            quickPick.hide();
        });
        quickPick.onDidHide(() => {
            quickPick.dispose();
            resolve(chosen);
        });
        quickPick.show();
    });
}

async function selectTimestep(ctx: Ctx, machine: vscode.Uri, target: ext.Timestep): Promise<void> {
    const status = await ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, {
        uri: ctx.protocolUri(machine),
        trace: target.trace,
        t: target.t,
    });
    ctx.selectionChanged(status);
}

/** "SRTR: Select Trace Timestep", also what the lens over `transition` runs. */
export const pickTimestep: Factory = (ctx) => async (argument?: unknown) => {
    let machine: vscode.Uri | undefined;
    if (typeof argument === "object" && argument !== null && typeof (argument as { uri?: unknown }).uri === "string") {
        machine = ctx.codeUri((argument as { uri: string }).uri);
    } else {
        machine = machineOrSay(ctx);
    }
    if (!machine) return;
    try {
        const listing = await ctx.execute<ext.TimestepListing>(ext.LIST_TIMESTEPS, { uri: ctx.protocolUri(machine) });
        if (!listing || listing.traces.length === 0) {
            void vscode.window.showInformationMessage(
                "SRTR: no project with traces names this machine: add a srtr.toml beside it with `machine = \"…\"` and a [traces] table",
            );
            return;
        }
        const choice = await pick(timestepItems(listing));
        if (!choice || choice.kind === "separator") return;
        let target: ext.Timestep;
        if (choice.kind === "ask") {
            const input = await vscode.window.showInputBox({
                title: `SRTR: a timestep of ${choice.trace}`,
                prompt: `t from ${choice.first} to ${choice.last}`,
                validateInput: (text) => {
                    const parsed = parseTimestep(text, choice.first, choice.last);
                    return typeof parsed === "string" ? parsed : undefined;
                },
            });
            if (input === undefined) return;
            const t = parseTimestep(input, choice.first, choice.last);
            if (typeof t === "string") return;
            target = { trace: choice.trace, t };
        } else {
            target = choice.target;
        }
        await selectTimestep(ctx, machine, target);
    } catch (error) {
        showError("selecting a trace timestep", error);
    }
};

/** What the lenses over corrections in srtr.toml run: select that correction. */
export const selectCorrection: Factory = (ctx) => async (argument?: unknown) => {
    if (typeof argument !== "object" || argument === null) return;
    try {
        const status = await ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, argument);
        ctx.selectionChanged(status);
        if (status?.summary) vscode.window.setStatusBarMessage(`SRTR: ${status.summary}`, 4_000);
    } catch (error) {
        showError("selecting the correction", error);
    }
};

/** "SRTR: Repair Parameters": the server repairs and applies the edit itself. */
export const repairParameters: Factory = (ctx) => async () => {
    const machine = machineOrSay(ctx);
    if (!machine) return;
    try {
        const result = await vscode.window.withProgress(
            { location: vscode.ProgressLocation.Notification, title: "SRTR: repairing parameters", cancellable: true },
            (_progress, token) => ctx.execute<ext.RepairResult>(ext.REPAIR, { uri: ctx.protocolUri(machine) }, token),
        );
        if (!result) {
            void vscode.window.showWarningMessage("SRTR: the server could not repair this machine (is it open?)");
        } else if (result.applied) {
            void vscode.window.showInformationMessage(`SRTR: repaired: ${result.summary}`);
        } else {
            void vscode.window.showWarningMessage(`SRTR: the repair was not applied: ${result.summary}`);
        }
    } catch (error) {
        // The server refuses with invalid-params and a reason when there is
        // nothing to repair, the corrections are impossible or it timed out:
        // an answer, not a failure.
        if (error instanceof ResponseError && error.code === ErrorCodes.InvalidParams) {
            void vscode.window.showWarningMessage(`SRTR: no repair: ${error.message}`);
        } else {
            showError("repair", error);
        }
    }
};

/**
 * "SRTR: Generate Code" (`srtr.generateCodeFiles`: the language client
 * registers the server's `srtr.generateCode` under that name itself): the
 * server writes the files of the project's `[codegen]`, and they are saved
 * here, since the `codegen-stale` diagnostic compares the files on disk.
 */
export const generateCode: Factory = (ctx) => async (given?: unknown) => {
    let argument: object | undefined = generateArgument(given);
    if (!argument) {
        const machine = machineOrSay(ctx);
        if (!machine) return;
        argument = { uri: ctx.protocolUri(machine) };
    }
    try {
        const result = await ctx.execute<ext.GenerateResult>(ext.GENERATE_CODE, argument);
        const outcome = generateOutcome(result);
        for (const file of outcome.save) {
            const uri = ctx.codeUri(file);
            const document = vscode.workspace.textDocuments.find((d) => d.uri.toString() === uri.toString());
            if (document?.isDirty) await document.save();
        }
        if (outcome.level === "info") void vscode.window.showInformationMessage(outcome.message);
        else void vscode.window.showWarningMessage(outcome.message);
    } catch (error) {
        if (error instanceof ResponseError && error.code === ErrorCodes.InvalidParams) {
            void vscode.window.showWarningMessage(refusalMessage(error.message));
        } else {
            showError("generating code", error);
        }
    }
};

/** The machine's srtr.toml on disk, found as the server finds it. */
function projectFileOf(machine: vscode.Uri): string | undefined {
    if (machine.scheme !== "file") return undefined;
    return findProjectFile(machine.fsPath, (p) => {
        try {
            return fs.statSync(p).isFile();
        } catch {
            return false;
        }
    });
}

/**
 * Runs `edit` (a server command that edits srtr.toml through the client) and
 * leaves srtr.toml as the user would expect what they recorded to be: saved,
 * unless they had unsaved changes of their own there. Whether it applied.
 */
async function editProjectFile(machine: vscode.Uri, edit: () => Promise<ext.AddCorrectionResult | null>): Promise<boolean> {
    const project = projectFileOf(machine);
    const wasDirty = vscode.workspace.textDocuments.find((d) => d.uri.fsPath === project)?.isDirty ?? false;
    const result = await edit();
    if (!result?.applied) return false;
    const document = vscode.workspace.textDocuments.find((d) => d.uri.fsPath === project);
    if (document && document.isDirty && !wasDirty) await document.save();
    return true;
}

/** "SRTR: Add Correction at Selected Timestep": asks for the state it should (or should not) have gone to. */
export const addCorrectionHere: Factory = (ctx) => async () => {
    const machine = machineOrSay(ctx);
    if (!machine) return;
    try {
        const uri = ctx.protocolUri(machine);
        const status = await ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, { uri });
        if (!status || status.trace === null || status.t === null) {
            const choice = await vscode.window.showWarningMessage("SRTR: select a trace timestep first", "Select Trace Timestep");
            if (choice) await vscode.commands.executeCommand("srtr.pickTimestep");
            return;
        }
        const listing = await ctx.execute<ext.TimestepListing>(ext.LIST_TIMESTEPS, { uri });
        const states = listing?.states ?? [];
        if (states.length === 0) {
            void vscode.window.showWarningMessage("SRTR: the machine has errors; fix them before adding a correction");
            return;
        }
        const chosen = await vscode.window.showQuickPick(correctionChoices(states, status.state), {
            title: `SRTR: at ${status.trace} t=${status.t} the machine should return…`,
            placeHolder: status.summary ?? undefined,
        });
        if (!chosen) return;
        const applied = await editProjectFile(machine, () =>
            ctx.execute<ext.AddCorrectionResult>(ext.ADD_CORRECTION, correctionArguments(uri, chosen)),
        );
        if (!applied) {
            void vscode.window.showWarningMessage("SRTR: the correction was not added");
            return;
        }
        const said = chosen.expectNot ? chosen.label : `expect ${chosen.label}`;
        void vscode.window.showInformationMessage(`SRTR: added a correction at ${status.trace} t=${status.t}: ${said}`);
    } catch (error) {
        showError("adding a correction", error);
    }
};

/**
 * "SRTR: Keep This Stretch": keeps what the robot did (`[[keep]]`, SPEC
 * §4.2) from the selected timestep to one picked after it, or the whole
 * trace. Given `{trace, from?, to?}` (a caller that knows the stretch), it
 * keeps that at once.
 */
export const keepStretch: Factory = (ctx) => async (given?: unknown) => {
    const machine = machineOrSay(ctx);
    if (!machine) return;
    try {
        const uri = ctx.protocolUri(machine);
        let stretch = given as { trace?: string; from?: number; to?: number } | undefined;
        if (!stretch?.trace) {
            const status = await ctx.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, { uri });
            if (!status || status.trace === null || status.t === null) {
                const choice = await vscode.window.showWarningMessage("SRTR: select a trace timestep first", "Select Trace Timestep");
                if (choice) await vscode.commands.executeCommand("srtr.pickTimestep");
                return;
            }
            const listing = await ctx.execute<ext.TimestepListing>(ext.LIST_TIMESTEPS, { uri });
            const from = { trace: status.trace, t: status.t };
            const whole = { row: "whole" as const, label: `${from.trace}: every timestep`, description: "the whole run" };
            const rows: (KeepEnd | typeof whole)[] = [whole, ...(listing ? keepEnds(listing, from) : [])];
            const chosen = await vscode.window.showQuickPick(rows, {
                title: `SRTR: keep what ${from.trace} did from t=${from.t} to…`,
            });
            if (!chosen) return;
            if (chosen.row === "whole") {
                stretch = { trace: from.trace };
            } else if (chosen.row === "ask") {
                const { first, last } = chosen;
                const typed = await vscode.window.showInputBox({
                    title: `SRTR: keep ${from.trace} from t=${first} to`,
                    prompt: `t=${first}–${last}`,
                    validateInput: (input) => {
                        const t = parseTimestep(input, first, last);
                        return typeof t === "string" ? t : undefined;
                    },
                });
                const to = typed === undefined ? undefined : parseTimestep(typed, first, last);
                if (typeof to !== "number") return;
                stretch = { trace: from.trace, from: from.t, to };
            } else {
                stretch = { trace: from.trace, from: from.t, to: chosen.to };
            }
        }
        const { trace, from, to } = stretch as { trace: string; from?: number; to?: number };
        const applied = await editProjectFile(machine, () =>
            ctx.execute<ext.AddCorrectionResult>(ext.ADD_KEEP, keepArguments(uri, trace, from, to)),
        );
        if (!applied) {
            void vscode.window.showWarningMessage("SRTR: the stretch was not kept");
            return;
        }
        const what = from === undefined && to === undefined ? "every timestep" : `t=${from ?? ""}..${to ?? ""}`;
        void vscode.window.showInformationMessage(`SRTR: keeping ${trace} ${what}`);
    } catch (error) {
        showError("keeping a stretch", error);
    }
};

/** "SRTR: Restart Server". */
export const restartServer: Factory = (ctx) => async () => {
    if (await ctx.restart()) vscode.window.setStatusBarMessage("SRTR: language server restarted", 3_000);
};

/** "SRTR: Show Residual": a read-only RSM document beside the machine. */
export const openResidual: Factory = (ctx) => async () => {
    const machine = machineOrSay(ctx);
    if (!machine) return;
    try {
        const uri = ResidualProvider.uriFor(machine);
        ctx.residuals.refresh();
        const document = await vscode.workspace.openTextDocument(uri);
        if (document.languageId !== "rsm") await vscode.languages.setTextDocumentLanguage(document, "rsm");
        await vscode.window.showTextDocument(document, { viewColumn: vscode.ViewColumn.Beside, preview: true, preserveFocus: true });
    } catch (error) {
        showError("showing the residual", error);
    }
};

/** "SRTR: Show State Graph": the machine's states and transitions, beside it. */
export const showStateGraph: Factory = (ctx) => () => {
    const machine = machineOrSay(ctx);
    if (machine) ctx.pictures.show("graph", machine);
    return Promise.resolve();
};

/** "SRTR: Show Timeline": the state each timestep of the selected trace returns, beside the machine. */
export const showTimeline: Factory = (ctx) => () => {
    const machine = machineOrSay(ctx);
    if (machine) ctx.pictures.show("timeline", machine);
    return Promise.resolve();
};
