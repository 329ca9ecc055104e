#!/usr/bin/env bash
# Installs what the real-VS-Code test (test/e2e/) needs, outside the repository,
# each only when missing: Debian's chromium, ripgrep and libkrb5-dev (code-server
# builds a kerberos module), and code-server 4.100.3 (VS Code 1.100.3, the last
# line that runs on Node 20) from npm into $SRTR_E2E_CACHE (default
# ~/.cache/srtr-e2e). Prints the path of the code-server entry script on its
# last line. scripts/test runs the same installer (scripts/lib/install.sh)
# before any test; this script is for `npm run test:e2e` on its own.
#
# code-server's own install downloads ripgrep from GitHub; the installer
# pre-seeds the archive it looks for with Debian's `rg`, so nothing but the npm
# registry and Debian are reached.

set -euo pipefail

# shellcheck source=../../scripts/lib/install.sh
source "$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)/scripts/lib/install.sh"

srtr_need_debian chromium ripgrep libkrb5-dev
srtr_need_code_server
echo "$SRTR_CODE_SERVER"
