# pre-commit (https://pre-commit.com) hooks for srtr.
#
#   repos:
#     - repo: https://example.invalid/srtr
#       rev: v0.1.0
#       hooks:
#         - id: srtr-check
#
# The hook checks every machine and every srtr.toml project of the repository
# (recorded corrections included), whichever files a commit touches. It runs
# when a commit touches any file a project reads: a machine, a srtr.toml, a
# trace (JSON Lines, MCAP, a ROS 2 bag's .mcap or .db3 files, compressed or
# not, and its metadata.yaml) or a ROS 2 parameters file (.yaml, .yml).
#
# `srtr-check` installs srtr's binary wheel (Z3 inside) into pre-commit's
# virtualenv: pre-commit runs `pip install .` of this repository, whose
# pyproject.toml depends on `srtr==VERSION`; no Rust and no libz3 needed.
# `srtr-check-system` runs the `srtr` already on PATH (a tarball, `cargo
# install`, a distribution's package) and installs nothing.
- id: srtr-check
  name: srtr check
  description: Check robot state machines (.rsm) and their recorded corrections.
  entry: srtr check
  language: python
  pass_filenames: false
  always_run: false
  files: (\.rsm|srtr\.toml|\.jsonl|\.mcap|\.mcap\.zstd|\.db3|\.db3\.zstd|\.yaml|\.yml)$
- id: srtr-check-system
  name: srtr check (srtr on PATH)
  description: Check robot state machines (.rsm) and their recorded corrections with the srtr on PATH.
  entry: srtr check
  language: system
  pass_filenames: false
  always_run: false
  files: (\.rsm|srtr\.toml|\.jsonl|\.mcap|\.mcap\.zstd|\.db3|\.db3\.zstd|\.yaml|\.yml)$
