// The language client: how `srtr lsp` is started, which documents it gets,
// what it is told at start (the repair settings), and the one piece of
// middleware — code lenses whose `srtr.selectTimestep` becomes a client-side
// command (timesteps.ts says why), and code actions whose `srtr.generateCode`
// becomes the extension's, which saves the generated files (generate.ts).

import * as vscode from "vscode";
import * as lc from "vscode-languageclient/node";

import { Config, SECTION } from "./config";
import { rewriteGenerateCommand } from "./generate";
import { rewriteLensCommand } from "./timesteps";

export interface ClientHooks {
    /** Lenses arrived for a document: the selection may have changed. */
    onLenses(document: vscode.TextDocument): void;
}

export function createClient(
    serverPath: string,
    env: Record<string, string | undefined>,
    config: Config,
    outputChannel: vscode.OutputChannel,
    hooks: ClientHooks,
): lc.LanguageClient {
    const executable: lc.Executable = {
        command: serverPath,
        args: ["lsp"],
        transport: lc.TransportKind.stdio,
        options: { env: { ...env, RUST_BACKTRACE: env["RUST_BACKTRACE"] ?? "1" } },
    };
    const serverOptions: lc.ServerOptions = { run: executable, debug: executable };
    const clientOptions: lc.LanguageClientOptions = {
        documentSelector: [
            { scheme: "file", language: "rsm" },
            { scheme: "untitled", language: "rsm" },
            // The project file, whatever language another extension gives it.
            { scheme: "file", pattern: "**/srtr.toml" },
            // ROS 2 parameters files: the server shows drift against the
            // machine on the one a project's `[deploy]` names (SPEC §6.1)
            // and leaves every other YAML file alone.
            { scheme: "file", language: "yaml" },
        ],
        // Read by the server at start; `synchronize.configurationSection`
        // sends `settings.srtr.*` again on every change
        // (workspace/didChangeConfiguration).
        initializationOptions: { repair: config.repair },
        synchronize: {
            configurationSection: SECTION,
            fileEvents: vscode.workspace.createFileSystemWatcher(
                "**/{srtr.toml,*.jsonl,*.ndjson,*.mcap,*.db3,*.yaml,*.yml,*.hpp,*.hh,*.hxx,*.h,*.py}",
            ),
        },
        outputChannel,
        traceOutputChannel: outputChannel,
        middleware: {
            provideCodeLenses: async (document, token, next) => {
                const lenses = await next(document, token);
                if (!lenses) return lenses;
                for (const lens of lenses) {
                    if (lens.command) lens.command = rewriteLensCommand(lens.command);
                }
                hooks.onLenses(document);
                return lenses;
            },
            provideCodeActions: async (document, range, context, token, next) => {
                const actions = await next(document, range, context, token);
                if (!actions) return actions;
                return actions.map((action) => {
                    if (action instanceof vscode.CodeAction) {
                        if (action.command) action.command = rewriteGenerateCommand(action.command);
                        return action;
                    }
                    return rewriteGenerateCommand(action);
                });
            },
        },
    };
    return new lc.LanguageClient(SECTION, "SRTR Language Server", serverOptions, clientOptions);
}
