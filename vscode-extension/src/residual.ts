// "SRTR: Show Residual": the residual transition function at the selected
// timestep as a read-only RSM document (`srtr-residual:` URIs), asked of the
// server each time VS Code reads it and refreshed when the selection changes.

import * as vscode from "vscode";

export const RESIDUAL_SCHEME = "srtr-residual";

export class ResidualProvider implements vscode.TextDocumentContentProvider {
    private readonly changed = new vscode.EventEmitter<vscode.Uri>();
    readonly onDidChange = this.changed.event;

    constructor(private readonly residualOf: (machine: vscode.Uri) => Promise<string>) {}

    /** The residual document of a machine: `srtr-residual:/<name> residual.rsm?<machine URI>`. */
    static uriFor(machine: vscode.Uri): vscode.Uri {
        const name = machine.path.split("/").pop()?.replace(/\.rsm$/, "") ?? "machine";
        return vscode.Uri.from({
            scheme: RESIDUAL_SCHEME,
            path: `/${name} residual.rsm`,
            query: machine.toString(),
        });
    }

    static machineOf(uri: vscode.Uri): vscode.Uri {
        return vscode.Uri.parse(uri.query);
    }

    async provideTextDocumentContent(uri: vscode.Uri): Promise<string> {
        try {
            return await this.residualOf(ResidualProvider.machineOf(uri));
        } catch (error) {
            return `// SRTR: no residual: ${error instanceof Error ? error.message : String(error)}\n`;
        }
    }

    /** Asks VS Code to read every open residual document again. */
    refresh(): void {
        for (const document of vscode.workspace.textDocuments) {
            if (document.uri.scheme === RESIDUAL_SCHEME) this.changed.fire(document.uri);
        }
    }

    /** The same, for the open residual documents of one machine. */
    refreshFor(machine: vscode.Uri): void {
        for (const document of vscode.workspace.textDocuments) {
            if (document.uri.scheme === RESIDUAL_SCHEME && document.uri.query === machine.toString()) {
                this.changed.fire(document.uri);
            }
        }
    }

    dispose(): void {
        this.changed.dispose();
    }
}
