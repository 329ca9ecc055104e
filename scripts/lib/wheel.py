"""Writes srtr's binary wheel from an unpacked release, with the standard library only.

Usage: python3 scripts/lib/wheel.py RELEASE_DIR VERSION TAG OUT_DIR

RELEASE_DIR is the tarball's folder (bin/srtr, lib/libz3.so.*); the wheel
holds them as srtr/bin/srtr and srtr/lib/, so the binary's run path
`$ORIGIN/../lib` finds Z3 inside the installed package, and a console script
`srtr` that execs the binary (srtr/__main__.py). A wheel is a zip with a
dist-info folder (PEP 427, PEP 376 RECORD); this writes one without maturin
or setuptools, so that scripts/release needs nothing from PyPI but Z3. It
does not check the binary: scripts/release has done that.
"""

import base64
import hashlib
import os
import stat
import sys
import zipfile

LAUNCHER = '''\
"""srtr: repair the parameters of robot state machines (the `srtr` command)."""
'''

MAIN = '''\
"""Runs the srtr binary bundled in this package, with the arguments given.

The binary finds the Z3 library beside it (srtr/lib) through its run path
`$ORIGIN/../lib`; nothing here touches LD_LIBRARY_PATH. exec replaces this
Python process, so signals and the exit status are the binary's own.
"""

import os
import sys


def binary():
    """The path of the bundled srtr executable."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "bin", "srtr")


def main():
    path = binary()
    os.execv(path, [path, *sys.argv[1:]])


if __name__ == "__main__":
    main()
'''

# The wheel's files keep one date (1980-01-01, the first zip can hold), so
# that two runs on the same binary write the same wheel.
DATE = (1980, 1, 1, 0, 0, 0)


def record_hash(data):
    digest = hashlib.sha256(data).digest()
    return "sha256=" + base64.urlsafe_b64encode(digest).rstrip(b"=").decode("ascii")


def metadata(version, summary):
    return (
        "Metadata-Version: 2.1\n"
        "Name: srtr\n"
        f"Version: {version}\n"
        f"Summary: {summary}\n"
        "License: MIT\n"
        "Requires-Python: >=3.8\n"
        "Classifier: Operating System :: POSIX :: Linux\n"
        "Classifier: Programming Language :: Rust\n"
        "Description-Content-Type: text/markdown\n"
        "\n"
        "The `srtr` command (CLI and language server) with the Z3 library it\n"
        "links bundled: no Rust toolchain or system libz3 needed. See the\n"
        "project's README for `srtr check`, `srtr repair` and `srtr lsp`.\n"
    )


def main(argv):
    if len(argv) != 5:
        sys.exit("usage: wheel.py RELEASE_DIR VERSION TAG OUT_DIR")
    release_dir, version, tag, out_dir = argv[1:]
    summary = "Repair the parameters of robot state machines from a few corrections"
    dist_info = f"srtr-{version}.dist-info"
    # (path in the wheel, bytes, executable?)
    files = [
        ("srtr/__init__.py", LAUNCHER.encode(), False),
        ("srtr/__main__.py", MAIN.encode(), False),
        ("srtr/bin/srtr", read(os.path.join(release_dir, "bin", "srtr")), True),
    ]
    lib_dir = os.path.join(release_dir, "lib")
    for name in sorted(os.listdir(lib_dir)):
        path = os.path.join(lib_dir, name)
        if os.path.islink(path):
            sys.exit(f"wheel.py: {path} is a symbolic link, which a wheel cannot hold")
        files.append((f"srtr/lib/{name}", read(path), name.startswith("lib")))
    files += [
        (f"{dist_info}/METADATA", metadata(version, summary).encode(), False),
        (
            f"{dist_info}/WHEEL",
            (
                "Wheel-Version: 1.0\n"
                "Generator: srtr scripts/release\n"
                "Root-Is-Purelib: false\n"
                f"Tag: {tag}\n"
            ).encode(),
            False,
        ),
        (
            f"{dist_info}/entry_points.txt",
            b"[console_scripts]\nsrtr = srtr.__main__:main\n",
            False,
        ),
    ]
    record = "".join(f"{name},{record_hash(data)},{len(data)}\n" for name, data, _ in files)
    record += f"{dist_info}/RECORD,,\n"
    files.append((f"{dist_info}/RECORD", record.encode(), False))

    out = os.path.join(out_dir, f"srtr-{version}-{tag}.whl")
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as wheel:
        for name, data, executable in files:
            info = zipfile.ZipInfo(name, DATE)
            mode = 0o755 if executable else 0o644
            info.external_attr = (stat.S_IFREG | mode) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            wheel.writestr(info, data)
    print(out)


def read(path):
    with open(path, "rb") as f:
        return f.read()


if __name__ == "__main__":
    main(sys.argv)
