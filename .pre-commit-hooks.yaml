# pre-commit (https://pre-commit.com) hooks for srtr.
#
#   repos:
#     - repo: https://example.invalid/srtr
#       rev: v0.1.0
#       hooks:
#         - id: srtr-check
#
# The hook checks every machine and every srtr.toml project of the repository
# (recorded corrections included), whichever files a commit touches.
- id: srtr-check
  name: srtr check
  description: Check robot state machines (.rsm) and their recorded corrections.
  entry: srtr check
  language: rust
  pass_filenames: false
  always_run: false
  files: (\.rsm|srtr\.toml|\.jsonl|\.mcap)$
