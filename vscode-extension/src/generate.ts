// What "SRTR: Generate Code" says and saves after `srtr.generateCode`
// (lsp_ext.ts): pure, so the unit tests run it without VS Code.

import type { GenerateResult } from "./lsp_ext";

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
