// srtr's schema for srtr.toml in Even Better TOML (taplo). package.json
// contributes it as `tomlValidation`, but Even Better TOML hands that
// relative url to taplo as it is, which cannot resolve it (taplo issue 322),
// so its users would get no schema. Until it does, this module copies the
// schema to the extension's global storage (a path that outlives upgrades,
// unlike the versioned install folder) and maps srtr.toml to that file's
// `file://` URI in the user's `evenBetterToml.schema.associations`, which
// Even Better TOML ranks above extensions' schemas. The `tomlValidation`
// entry stays for TOML extensions that do resolve it, Even Better TOML once
// it is fixed.
//
// It acts on activation, when extensions are installed or removed, and when
// `srtr.tomlSchema.associate` changes; schema_association.ts decides what is
// written, and never replaces a mapping the user made. Failures go to the
// output channel: a missing schema is no reason to fail activation.

import * as fs from "node:fs/promises";
import * as path from "node:path";
import { pathToFileURL } from "node:url";
import * as vscode from "vscode";

import { Config } from "./config";
import { ASSOCIATION_KEY, associationChange } from "./schema_association";

export const EVEN_BETTER_TOML = "tamasfe.even-better-toml";
const SECTION = "evenBetterToml";
const SETTING = "schema.associations";
const SCHEMA_FILE = "srtr.toml.schema.json";
/** The global-state key of the URI the extension last wrote under ASSOCIATION_KEY. */
const WRITTEN = "srtr.tomlSchema.written";

/**
 * Writes `content` to `folder/name` unless it holds exactly that already;
 * through a temporary file and a rename, so that taplo never reads half a schema.
 */
async function writeIfChanged(folder: string, name: string, content: Buffer): Promise<string> {
    const target = path.join(folder, name);
    const existing = await fs.readFile(target).catch(() => undefined);
    if (existing?.equals(content)) return target;
    await fs.mkdir(folder, { recursive: true });
    const temporary = `${target}.${process.pid}.tmp`;
    await fs.writeFile(temporary, content);
    await fs.rename(temporary, target);
    return target;
}

class TomlSchema {
    /** The syncs in order: an event during one waits for it. */
    private queue: Promise<void> = Promise.resolve();

    constructor(
        private readonly context: vscode.ExtensionContext,
        private readonly config: Config,
        private readonly output: vscode.OutputChannel,
    ) {}

    sync(): void {
        this.queue = this.queue.then(() =>
            this.run().catch((error: unknown) => {
                const message = error instanceof Error ? error.message : String(error);
                this.output.appendLine(`SRTR: associating the srtr.toml schema with Even Better TOML: ${message}`);
            }),
        );
    }

    private async run(): Promise<void> {
        // Without it the setting is not registered, and VS Code refuses to write it.
        if (!vscode.extensions.getExtension(EVEN_BETTER_TOML)) return;
        const schema = this.config.associateTomlSchema ? await this.copySchema() : undefined;
        const section = vscode.workspace.getConfiguration(SECTION);
        const change = associationChange({
            associations: section.inspect(SETTING)?.globalValue,
            written: this.context.globalState.get<string>(WRITTEN),
            schema,
        });
        if (change.kind === "unchanged") {
            if (change.reason === "user") {
                this.output.appendLine(`SRTR: kept your own ${SECTION}.${SETTING} entry for ${ASSOCIATION_KEY}`);
            }
            return;
        }
        // Remember a URI before writing it and forget one after removing it:
        // if the second step fails, the next sync still knows the key as ours.
        if (change.written !== undefined) await this.context.globalState.update(WRITTEN, change.written);
        await section.update(SETTING, change.associations, vscode.ConfigurationTarget.Global);
        if (change.written === undefined) await this.context.globalState.update(WRITTEN, undefined);
        this.output.appendLine(
            change.written === undefined
                ? `SRTR: removed the srtr.toml schema from ${SECTION}.${SETTING}`
                : `SRTR: Even Better TOML checks srtr.toml against ${change.written}`,
        );
    }

    /** The schema copied into global storage; its `file://` URI. */
    private async copySchema(): Promise<string> {
        const storage = this.context.globalStorageUri;
        if (storage.scheme !== "file") throw new Error(`global storage is not on disk (${storage.toString()}); taplo reads file:// schemas`);
        const content = await fs.readFile(path.join(this.context.extensionPath, "schemas", SCHEMA_FILE));
        return pathToFileURL(await writeIfChanged(storage.fsPath, SCHEMA_FILE, content)).href;
    }
}

/** Keeps Even Better TOML's association with srtr's schema; dispose to stop. */
export function associateTomlSchema(context: vscode.ExtensionContext, config: Config, output: vscode.OutputChannel): vscode.Disposable {
    const schema = new TomlSchema(context, config, output);
    schema.sync();
    return vscode.Disposable.from(
        vscode.extensions.onDidChange(() => schema.sync()),
        vscode.workspace.onDidChangeConfiguration((event) => {
            if (Config.affectsTomlSchema(event)) schema.sync();
        }),
    );
}
