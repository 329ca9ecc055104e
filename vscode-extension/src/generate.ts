// What "SRTR: Generate Code" says and saves after `srtr.generateCode`
// (lsp_ext.ts): pure, so the unit tests run it without VS Code.

import { GENERATE_CODE, type GenerateResult } from "./lsp_ext";

/** The extension's command ("SRTR: Generate Code"), which saves what the server wrote. */
export const GENERATE_CODE_FILES = "srtr.generateCodeFiles";

/** What a code action's command looks like to this module (a vscode.Command). */
export interface ActionCommand {
    title: string;
    command: string;
    arguments?: unknown[];
}

/**
 * The quick fix of `codegen-stale` runs the server's `srtr.generateCode`,
 * which would leave the generated files unsaved (and so still stale on
 * disk): it runs the extension's command instead, with the same argument.
 */
export function rewriteGenerateCommand<C extends ActionCommand>(command: C): C {
    if (command.command !== GENERATE_CODE) return command;
    return { ...command, command: GENERATE_CODE_FILES };
}

/** The argument of the extension's command when the quick fix gives one: `{project}` or `{uri}`. */
export function generateArgument(argument: unknown): { project: string } | { uri: string } | undefined {
    if (typeof argument !== "object" || argument === null) return undefined;
    const { project, uri } = argument as { project?: unknown; uri?: unknown };
    if (typeof project === "string") return { project };
    if (typeof uri === "string") return { uri };
    return undefined;
}

export interface GenerateOutcome {
    level: "info" | "warning";
    message: string;
    /** The files to save (protocol URIs): the server's edit leaves them unsaved. */
    save: string[];
}

/** The outcome of the server's answer (null: no machine the server knows). */
export function generateOutcome(result: GenerateResult | null): GenerateOutcome {
    if (!result) {
        return {
            level: "warning",
            message: "SRTR: the server could not generate code for this machine (is it open, with a srtr.toml?)",
            save: [],
        };
    }
    if (result.applied) {
        return { level: "info", message: `SRTR: ${result.summary}`, save: result.files };
    }
    if (result.files.length === 0) {
        return { level: "info", message: `SRTR: ${result.summary}`, save: [] };
    }
    return { level: "warning", message: `SRTR: the generated code was not written: ${result.summary}`, save: [] };
}

/** The server's refusal (invalid params: no [codegen], machine errors, …) as the warning shown. */
export function refusalMessage(reason: string): string {
    return `SRTR: no code generated: ${reason}`;
}
