// The order in which the server is looked for, the checks of `--version`,
// and the messages when it is not found.
import assert from "node:assert/strict";
import { chmodSync, mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import * as path from "node:path";
import { after, describe, it } from "node:test";

import {
    bundledEnv,
    candidates,
    findServer,
    notFoundMessage,
    parseVersion,
    runVersion,
    skippedMessage,
    type Environment,
    type Probe,
} from "../../src/server_path";

function environment(overrides: Partial<Environment> & { files?: string[] }): Environment {
    const files = new Set(overrides.files ?? []);
    return {
        env: {},
        setting: null,
        extensionPath: "/ext",
        platform: "linux",
        homedir: "/home/u",
        isFile: (p) => files.has(p),
        ...overrides,
    };
}

describe("candidates", () => {
    it("tries the env var, the setting, the bundled binary, then PATH, in that order", () => {
        const list = candidates(
            environment({
                env: { SRTR_SERVER_PATH: "/opt/srtr", PATH: "/usr/local/bin:/usr/bin" },
                setting: "~/bin/srtr",
                files: ["/ext/server/srtr", "/usr/bin/srtr"],
            }),
        );
        assert.deepEqual(list, [
            { path: "/opt/srtr", source: "env" },
            { path: "/home/u/bin/srtr", source: "setting" },
            { path: "/ext/server/srtr", source: "bundled" },
            { path: "/usr/bin/srtr", source: "PATH" },
        ]);
    });

    it("skips what is unset or absent, and takes the first srtr on PATH", () => {
        const list = candidates(
            environment({
                env: { SRTR_SERVER_PATH: "  ", PATH: "/a::/b:/c" },
                setting: "",
                files: ["/b/srtr", "/c/srtr"],
            }),
        );
        assert.deepEqual(list, [{ path: "/b/srtr", source: "PATH" }]);
    });

    it("finds nothing when nothing is there", () => {
        assert.deepEqual(candidates(environment({ env: { PATH: "/usr/bin" } })), []);
    });

    it("keeps an explicit path even when it is not a file: --version says why", () => {
        const list = candidates(environment({ setting: "/nowhere/srtr" }));
        assert.deepEqual(list, [{ path: "/nowhere/srtr", source: "setting" }]);
    });

    it("uses srtr.exe and ; on Windows", () => {
        const list = candidates(
            environment({
                platform: "win32",
                env: { Path: "C:\\tools;C:\\bin" },
                extensionPath: "/ext",
                files: [path.join("C:\\bin", "srtr.exe")],
            }),
        );
        assert.deepEqual(list, [{ path: path.join("C:\\bin", "srtr.exe"), source: "PATH" }]);
    });
});

describe("findServer", () => {
    const list = [
        { path: "/opt/srtr", source: "env" as const },
        { path: "/usr/bin/srtr", source: "PATH" as const },
    ];

    it("takes the first candidate whose --version works, and says which explicit ones failed", async () => {
        const probed: string[] = [];
        const probe = (p: string): Promise<Probe> => {
            probed.push(p);
            return Promise.resolve(p === "/usr/bin/srtr" ? { ok: true, version: "srtr 0.1.0" } : { ok: false, error: "no such file" });
        };
        const found = await findServer(list, probe);
        assert.ok("candidate" in found);
        assert.equal(found.candidate.path, "/usr/bin/srtr");
        assert.equal(found.version, "srtr 0.1.0");
        assert.deepEqual(probed, ["/opt/srtr", "/usr/bin/srtr"]);
        assert.equal(
            skippedMessage(found),
            "SRTR: /opt/srtr (from $SRTR_SERVER_PATH): no such file; using /usr/bin/srtr (from PATH) instead.",
        );
    });

    it("stops at the first that works", async () => {
        const probed: string[] = [];
        const found = await findServer(list, (p) => {
            probed.push(p);
            return Promise.resolve({ ok: true, version: "srtr 0.1.0" });
        });
        assert.ok("candidate" in found);
        assert.equal(skippedMessage(found), undefined);
        assert.deepEqual(probed, ["/opt/srtr"]);
    });

    it("reports every failure, and the message says what to do", async () => {
        const found = await findServer(list, () => Promise.resolve({ ok: false, error: "not executable" }));
        assert.ok("tried" in found);
        assert.equal(
            notFoundMessage(found.tried),
            "SRTR: the language server cannot start: no working `srtr` binary was found; tried " +
                "/opt/srtr (from $SRTR_SERVER_PATH): not executable; /usr/bin/srtr (from PATH): not executable. " +
                "Install it (`cargo install --path .` in the srtr repository puts `srtr` on PATH) or set srtr.server.path to the binary.",
        );
    });

    it("says when there was nothing to try", () => {
        assert.match(notFoundMessage([]), /^SRTR: the language server cannot start: no `srtr` binary was found: .* set srtr\.server\.path/);
    });
});

describe("--version", () => {
    const dir = mkdtempSync(path.join(tmpdir(), "srtr-server-path-"));
    after(() => rmSync(dir, { recursive: true, force: true }));

    function script(name: string, body: string): string {
        const file = path.join(dir, name);
        writeFileSync(file, `#!/bin/sh\n${body}\n`);
        chmodSync(file, 0o755);
        return file;
    }

    it("parses srtr's version line only", () => {
        assert.equal(parseVersion("srtr 0.1.0\n"), "srtr 0.1.0");
        assert.equal(parseVersion("rust-analyzer 1.0"), undefined);
        assert.equal(parseVersion(""), undefined);
    });

    it("accepts a binary that prints `srtr <version>`", async () => {
        assert.deepEqual(await runVersion(script("good", "echo 'srtr 0.1.0'")), { ok: true, version: "srtr 0.1.0" });
    });

    it("says why others fail", async () => {
        assert.deepEqual(await runVersion(path.join(dir, "missing")), { ok: false, error: "no such file" });
        const notExecutable = path.join(dir, "plain");
        writeFileSync(notExecutable, "");
        assert.deepEqual(await runVersion(notExecutable), { ok: false, error: "not executable" });
        assert.deepEqual(await runVersion(script("other", "echo 'something 1.0'")), {
            ok: false,
            error: '`--version` printed "something 1.0", not `srtr <version>`',
        });
        const failing = await runVersion(script("bad", "echo broken >&2; exit 3"));
        assert.deepEqual(failing, { ok: false, error: "`--version` failed: broken" });
        const slow = await runVersion(script("slow", "sleep 5"), 200);
        assert.deepEqual(slow, { ok: false, error: "`--version` did not answer within 200 ms" });
    });
});

describe("bundledEnv", () => {
    const extension = "/home/u/.vscode/extensions/srtr.srtr-0.1.0-linux-x64";
    const bundled = path.join(extension, "server", "srtr");

    it("puts server/ first on LD_LIBRARY_PATH for the bundled server", () => {
        assert.deepEqual(bundledEnv(bundled, extension, { HOME: "/home/u" }), {
            HOME: "/home/u",
            LD_LIBRARY_PATH: path.join(extension, "server"),
        });
        assert.equal(
            bundledEnv(bundled, extension, { LD_LIBRARY_PATH: "/opt/lib" }).LD_LIBRARY_PATH,
            `${path.join(extension, "server")}${path.delimiter}/opt/lib`,
        );
    });

    it("leaves any other server's environment alone", () => {
        const env = { LD_LIBRARY_PATH: "/opt/lib" };
        assert.equal(bundledEnv("/usr/bin/srtr", extension, env), env);
        assert.equal(bundledEnv(path.join(extension, "srtr"), extension, env), env);
    });
});
