// The extension's state while it runs: the language client (started once a
// server is found, restartable), the status bar item with the selected trace
// timestep (and an event when it changes), the residual documents, the
// picture panels, and typed calls of the server's commands.

import * as fs from "node:fs";
import * as os from "node:os";
import * as vscode from "vscode";
import * as lc from "vscode-languageclient/node";

import { createClient } from "./client";
import { Config } from "./config";
import * as ext from "./lsp_ext";
import { PicturePanels } from "./picture_panels";
import { ResidualProvider } from "./residual";
import * as serverPath from "./server_path";
import { statusText, statusTooltip } from "./timesteps";

function isFile(p: string): boolean {
    try {
        return fs.statSync(p).isFile();
    } catch {
        return false;
    }
}

/** Whether a document is a machine the server knows (a `.rsm` on disk or untitled). */
export function isMachine(document: vscode.TextDocument): boolean {
    return document.languageId === "rsm" && (document.uri.scheme === "file" || document.uri.scheme === "untitled");
}

function isProjectFile(document: vscode.TextDocument): boolean {
    return document.uri.scheme === "file" && document.uri.path.endsWith("/srtr.toml");
}

export class Ctx {
    readonly config = new Config();
    readonly output = vscode.window.createOutputChannel("SRTR Language Server");
    private readonly statusItem: vscode.StatusBarItem;
    readonly residuals: ResidualProvider;
    readonly pictures: PicturePanels;
    private readonly selectionEmitter = new vscode.EventEmitter<ext.SelectionStatus>();
    /** The selected timestep changed (as the status bar learns it). */
    readonly onDidChangeSelection = this.selectionEmitter.event;
    /** `trace:t` of the selection last shown, so that the event fires only on a change. */
    private lastSelection: string | undefined;
    private client: lc.LanguageClient | undefined;
    /** The machine the commands are about when no RSM editor is active. */
    private lastMachine: vscode.Uri | undefined;
    private statusTimer: NodeJS.Timeout | undefined;

    constructor(private readonly extension: vscode.ExtensionContext) {
        this.statusItem = vscode.window.createStatusBarItem("srtr.timestep", vscode.StatusBarAlignment.Left, 10);
        this.statusItem.name = "SRTR Trace Timestep";
        this.statusItem.command = "srtr.pickTimestep";
        this.residuals = new ResidualProvider(async (machine) => {
            const residual = await this.execute<ext.Residual>(ext.SHOW_RESIDUAL, { uri: this.protocolUri(machine) });
            return residual?.text ?? "// SRTR: the server has no residual for this machine (is it open?)\n";
        });
        this.pictures = new PicturePanels(this);
        extension.subscriptions.push(this.output, this.statusItem, this.residuals, this.selectionEmitter, this.pictures);
    }

    get running(): boolean {
        return this.client?.isRunning() ?? false;
    }

    /** Finds the server and starts the client; shows an actionable error when no server works. */
    async start(): Promise<boolean> {
        const list = serverPath.candidates({
            env: process.env,
            setting: this.config.serverPath,
            extensionPath: this.extension.extensionPath,
            platform: process.platform,
            homedir: os.homedir(),
            isFile,
        });
        const envOf = (p: string) => serverPath.bundledEnv(p, this.extension.extensionPath, process.env);
        const found = await serverPath.findServer(list, (p) => serverPath.runVersion(p, undefined, envOf(p)));
        if (!("candidate" in found)) {
            const message = serverPath.notFoundMessage(found.tried);
            this.output.appendLine(message);
            void vscode.window.showErrorMessage(message, "Open Settings", "Show Log").then((choice) => {
                if (choice === "Open Settings") {
                    void vscode.commands.executeCommand("workbench.action.openSettings", "srtr.server.path");
                } else if (choice === "Show Log") {
                    this.output.show();
                }
            });
            return false;
        }
        const skipped = serverPath.skippedMessage(found);
        if (skipped) {
            this.output.appendLine(skipped);
            void vscode.window.showWarningMessage(skipped);
        }
        this.output.appendLine(`Using ${found.candidate.path} (${found.version}, from ${found.candidate.source})`);
        const client = createClient(found.candidate.path, envOf(found.candidate.path), this.config, this.output, {
            // The server asks for lenses again whenever the selection, the
            // project or the machine changed: the moment to refresh what
            // depends on them.
            onLenses: (document) => {
                if (vscode.window.activeTextEditor?.document === document) this.scheduleStatus();
                this.residuals.refreshFor(document.uri);
            },
        });
        this.client = client;
        try {
            await client.start();
        } catch (error) {
            const message = `SRTR: the language server (${found.candidate.path} lsp) failed to start: ${error instanceof Error ? error.message : String(error)}`;
            this.output.appendLine(message);
            void vscode.window.showErrorMessage(message, "Show Log").then((choice) => {
                if (choice === "Show Log") this.output.show();
            });
            return false;
        }
        await vscode.commands.executeCommand("setContext", "srtr.active", true);
        await this.refreshStatus();
        return true;
    }

    async stop(): Promise<void> {
        const client = this.client;
        this.client = undefined;
        if (client) {
            try {
                await client.stop(5_000);
            } catch (error) {
                this.output.appendLine(`SRTR: stopping the server: ${String(error)}`);
            }
            await client.dispose().catch(() => undefined);
        }
        await vscode.commands.executeCommand("setContext", "srtr.active", false);
    }

    async restart(): Promise<boolean> {
        await this.stop();
        return this.start();
    }

    /** The URI the server knows a document by. */
    protocolUri(uri: vscode.Uri): string {
        return this.client ? this.client.code2ProtocolConverter.asUri(uri) : uri.toString();
    }

    codeUri(uri: string): vscode.Uri {
        return this.client ? this.client.protocol2CodeConverter.asUri(uri) : vscode.Uri.parse(uri);
    }

    /** Runs one of the server's commands; errors carry the server's message. */
    async execute<T>(command: string, argument: object, token?: vscode.CancellationToken): Promise<T | null> {
        if (!this.client || !this.client.isRunning()) {
            throw new Error("the srtr language server is not running (run “SRTR: Restart Server”)");
        }
        const params: lc.ExecuteCommandParams = { command, arguments: [argument] };
        return (await this.client.sendRequest(lc.ExecuteCommandRequest.type, params, token)) as T | null;
    }

    /** The machine a command is about: the active RSM editor, else the last one used. */
    machine(): vscode.Uri | undefined {
        const active = vscode.window.activeTextEditor?.document;
        if (active && isMachine(active)) {
            this.lastMachine = active.uri;
            return active.uri;
        }
        if (this.lastMachine && vscode.workspace.textDocuments.some((d) => d.uri.toString() === this.lastMachine?.toString())) {
            return this.lastMachine;
        }
        const open = vscode.workspace.textDocuments.find(isMachine);
        return open?.uri;
    }

    /** Shows `status` in the status bar. */
    showStatus(status: ext.SelectionStatus | null): void {
        this.statusItem.text = statusText(status);
        this.statusItem.tooltip = statusTooltip(status);
        this.statusItem.show();
        const key = status && status.trace !== null ? `${status.trace}:${status.t}` : undefined;
        if (status && key !== this.lastSelection) {
            this.lastSelection = key;
            this.selectionEmitter.fire(status);
        }
    }

    /** Asks the server for the selection (`srtr.selectTimestep {uri}` selects nothing). */
    async refreshStatus(): Promise<void> {
        const active = vscode.window.activeTextEditor?.document;
        const relevant = active && (isMachine(active) || isProjectFile(active));
        // A picture panel in front is about its machine: keep its selection shown.
        const machine = relevant ? this.machine() : this.pictures.activeMachine();
        if (!machine || !this.running) {
            this.statusItem.hide();
            return;
        }
        try {
            const status = await this.execute<ext.SelectionStatus>(ext.SELECT_TIMESTEP, { uri: this.protocolUri(machine) });
            if (status && status.trace !== null) this.showStatus(status);
            else this.statusItem.hide();
        } catch (error) {
            this.output.appendLine(`SRTR: reading the selected timestep: ${String(error)}`);
            this.statusItem.hide();
        }
    }

    /** A status refresh soon, once for a burst of events. */
    scheduleStatus(): void {
        if (this.statusTimer) clearTimeout(this.statusTimer);
        this.statusTimer = setTimeout(() => {
            this.statusTimer = undefined;
            void this.refreshStatus();
        }, 100);
    }

    /** After the selection changed: status bar, residual documents. */
    selectionChanged(status: ext.SelectionStatus | null): void {
        if (status && status.trace !== null) this.showStatus(status);
        this.residuals.refresh();
    }
}
