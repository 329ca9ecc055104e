// The extension's entry point: activate → Ctx → register the commands →
// start the server. The commands are registered before the server starts,
// so that when it cannot start they say so instead of "command not found".
// The srtr.toml schema is handed to Even Better TOML on the side: it needs
// no server, and activation does not wait for it.

import * as vscode from "vscode";

import * as commands from "./commands";
import { Config } from "./config";
import { Ctx } from "./ctx";
import { GENERATE_CODE_FILES } from "./generate";
import { RESIDUAL_SCHEME } from "./residual";
import { associateTomlSchema } from "./toml_schema";

let ctx: Ctx | undefined;

export async function activate(context: vscode.ExtensionContext): Promise<void> {
    const current = new Ctx(context);
    ctx = current;
    const register = (id: string, factory: commands.Factory): void => {
        const handler = factory(current);
        context.subscriptions.push(vscode.commands.registerCommand(id, handler));
    };
    register("srtr.pickTimestep", commands.pickTimestep);
    register("srtr.selectCorrection", commands.selectCorrection);
    register("srtr.repairParameters", commands.repairParameters);
    register("srtr.addCorrectionHere", commands.addCorrectionHere);
    register("srtr.keepStretch", commands.keepStretch);
    register("srtr.restartServer", commands.restartServer);
    register("srtr.openResidual", commands.openResidual);
    register("srtr.showStateGraph", commands.showStateGraph);
    register("srtr.showTimeline", commands.showTimeline);
    register(GENERATE_CODE_FILES, commands.generateCode);
    context.subscriptions.push(
        associateTomlSchema(context, current.config, current.output),
        vscode.workspace.registerTextDocumentContentProvider(RESIDUAL_SCHEME, current.residuals),
        vscode.window.onDidChangeActiveTextEditor(() => current.scheduleStatus()),
        vscode.workspace.onDidSaveTextDocument((document) => {
            if (document.uri.path.endsWith("/srtr.toml")) current.scheduleStatus();
        }),
        vscode.workspace.onDidChangeConfiguration(async (event) => {
            if (!Config.needsRestart(event)) return;
            const choice = await vscode.window.showInformationMessage(
                "SRTR: srtr.server.path changed; restart the language server?",
                "Restart",
            );
            if (choice === "Restart") await current.restart();
        }),
    );
    await current.start();
}

export async function deactivate(): Promise<void> {
    await ctx?.stop();
    ctx = undefined;
}
