#!/usr/bin/env bash
# Installs what the real-VS-Code test (test/e2e/) needs, outside the repository
# and only when missing: Debian's chromium, ripgrep and libkrb5-dev (code-server
# builds a kerberos module), and code-server 4.100.3 (VS Code 1.100.3, the last
# line that runs on Node 20) from npm into a cache folder. Prints the path of
# the code-server entry script on its last line.
#
# The cache is $SRTR_E2E_CACHE, else $XDG_CACHE_HOME/srtr-e2e, else
# ~/.cache/srtr-e2e. code-server's own install downloads ripgrep from GitHub;
# we pre-seed the archive it looks for with Debian's `rg`, so nothing but the
# npm registry and Debian are reached.

set -euo pipefail

version="4.100.3"
cache="${SRTR_E2E_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/srtr-e2e}"
prefix="$cache/code-server-$version"
entry="$prefix/node_modules/code-server/out/node/entry.js"

log() { printf 'install-e2e: %s\n' "$*" >&2; }

missing=()
[ -x /usr/bin/chromium ] || missing+=(chromium)
[ -x /usr/bin/rg ] || missing+=(ripgrep)
[ -e /usr/include/krb5.h ] || [ -e /usr/include/krb5/krb5.h ] || missing+=(libkrb5-dev)
if [ "${#missing[@]}" -gt 0 ]; then
    log "installing ${missing[*]} with apt-get"
    if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >&2
fi

if [ -f "$prefix/.installed" ] && [ -f "$entry" ]; then
    echo "$entry"
    exit 0
fi

log "installing code-server $version into $prefix (about 70 s, 300 MB)"
rm -rf "$prefix"
mkdir -p "$prefix"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# @vscode/ripgrep's postinstall looks for this archive in $TMPDIR before it
# downloads; it extracts `rg` from it into its bin/.
ripgrep_cache="$tmp/vscode-ripgrep-cache-1.15.11"
mkdir -p "$ripgrep_cache"
tar -czf "$ripgrep_cache/ripgrep-v13.0.0-10-x86_64-unknown-linux-musl.tar.gz" -C /usr/bin rg

printf '{ "name": "srtr-e2e-code-server", "private": true }\n' >"$prefix/package.json"
(
    cd "$prefix"
    # code-server's postinstall runs `npm install` in its VS Code and builds
    # native modules: it needs its install scripts, and those of the modules
    # it installs (npm 11 blocks dependency scripts by default).
    TMPDIR="$tmp" \
        npm_config_yes=true \
        npm_config_unsafe_perm=true \
        npm_config_dangerously_allow_all_scripts=true \
        npm_config_ignore_scripts=false \
        npm_config_update_notifier=false \
        npm_config_fund=false \
        npm_config_audit=false \
        npm install --no-save --foreground-scripts "code-server@$version" >&2
)
if [ ! -f "$entry" ]; then
    log "code-server installed, but $entry is missing"
    exit 1
fi
XDG_CONFIG_HOME="$tmp/config" XDG_DATA_HOME="$tmp/data" node "$entry" --version >&2
touch "$prefix/.installed"
echo "$entry"
