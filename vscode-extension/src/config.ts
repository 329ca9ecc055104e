// The extension's settings (package.json `contributes.configuration`), read
// fresh each time: what the server is started with and what the repair uses.

import * as vscode from "vscode";

export const SECTION = "srtr";

/** The repair options the server takes as defaults; srtr.toml's `[repair]` wins. */
export interface RepairSettings {
    penalty: number;
    cost: "absolute" | "relative" | "range";
    timeoutMs: number;
}

export class Config {
    private get section(): vscode.WorkspaceConfiguration {
        return vscode.workspace.getConfiguration(SECTION);
    }

    get serverPath(): string | null {
        return this.section.get<string | null>("server.path") ?? null;
    }

    get repair(): RepairSettings {
        const section = this.section;
        return {
            penalty: section.get<number>("repair.penalty", 1),
            cost: section.get<RepairSettings["cost"]>("repair.cost", "absolute"),
            timeoutMs: section.get<number>("repair.timeoutMs", 10_000),
        };
    }

    /** Whether a change of settings means the server must be restarted. */
    static needsRestart(event: vscode.ConfigurationChangeEvent): boolean {
        return event.affectsConfiguration(`${SECTION}.server.path`);
    }
}
