// Where a machine's project file is: the nearest srtr.toml in its folder or
// above, as the server finds it (SPEC §6). Pure: the file test is passed in.

import * as path from "node:path";

export const PROJECT_FILE = "srtr.toml";

export function findProjectFile(machinePath: string, isFile: (p: string) => boolean): string | undefined {
    let dir = path.dirname(machinePath);
    for (;;) {
        const candidate = path.join(dir, PROJECT_FILE);
        if (isFile(candidate)) return candidate;
        const parent = path.dirname(dir);
        if (parent === dir) return undefined;
        dir = parent;
    }
}
