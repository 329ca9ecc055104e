// The extension's settings (package.json `contributes.configuration`), read
// fresh each time: what the server is started with, what the repair uses,
// and whether Even Better TOML is given the srtr.toml schema.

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

    /** Whether Even Better TOML's settings map srtr.toml to the schema (toml_schema.ts). */
    get associateTomlSchema(): boolean {
        return this.section.get<boolean>("tomlSchema.associate", true);
    }

    /** Whether a change of settings means the server must be restarted. */
    static needsRestart(event: vscode.ConfigurationChangeEvent): boolean {
        return event.affectsConfiguration(`${SECTION}.server.path`);
    }

    /** Whether a change of settings asks for the schema association to be looked at again. */
    static affectsTomlSchema(event: vscode.ConfigurationChangeEvent): boolean {
        return event.affectsConfiguration(`${SECTION}.tomlSchema.associate`);
    }
}
