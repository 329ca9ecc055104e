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
- id: srtr-check
  name: srtr check
  description: Check robot state machines (.rsm) and their recorded corrections.
  entry: srtr check
  language: rust
  pass_filenames: false
  always_run: false
  files: (\.rsm|srtr\.toml|\.jsonl|\.mcap|\.mcap\.zstd|\.db3|\.db3\.zstd|\.yaml|\.yml)$
