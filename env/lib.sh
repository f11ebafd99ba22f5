# Shared by env/bootstrap and env/run (sourced, not executed).
# Where the Debian 13 root lives: outside the repo, keyed by the package list so a change rebuilds it.
SKINFEM_REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
SKINFEM_PACKAGES="$SKINFEM_REPO/env/packages.txt"
_pkg_hash=$(grep -v '^\s*#' "$SKINFEM_PACKAGES" | sed '/^\s*$/d' | sort | sha256sum | cut -c1-12)
SKINFEM_CACHE="${SKINFEM_ENV_CACHE:-/var/cache/skinfem}"
SKINFEM_ROOT="$SKINFEM_CACHE/trixie-$_pkg_hash"
# ffcx/cffi JIT cache (kept across rebuilds of the root; mounted as ~/.cache inside it); point it at an empty
# folder to measure a cold start: SKINFEM_JIT_CACHE=/tmp/cold make test
SKINFEM_JIT_CACHE="${SKINFEM_JIT_CACHE:-$SKINFEM_CACHE/home-cache}"

skinfem_packages() { grep -v '^\s*#' "$SKINFEM_PACKAGES" | sed '/^\s*$/d' | tr '\n' ' '; }

# True where this machine already runs dolfinx >= 0.9 (Debian 13, the Docker image): no root is needed.
skinfem_native_ok() {
  [ "${SKINFEM_FORCE_ROOT:-0}" = 1 ] && return 1
  python3 - <<'PY' >/dev/null 2>&1
import dolfinx, sys
major, minor = (int(x) for x in dolfinx.__version__.split(".")[:2])
sys.exit(0 if (major, minor) >= (0, 9) else 1)
PY
}

skinfem_root_ready() { [ -f "$SKINFEM_ROOT/.skinfem-ready" ]; }

# The host's own Debian mirror (from its apt sources), so no mirror address is written into this repo.
skinfem_host_mirror() {
  if [ -n "${SKINFEM_DEBIAN_MIRROR:-}" ]; then echo "$SKINFEM_DEBIAN_MIRROR"; return; fi
  local uri
  uri=$(cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '/^URIs:/ {for (i=2;i<=NF;i++) print $i}' \
        | grep -E '/debian/?$' | head -n1)
  [ -n "$uri" ] || uri=$(grep -hE '^deb ' /etc/apt/sources.list 2>/dev/null | awk '{print $2}' \
        | grep -E '/debian/?$' | head -n1)
  [ -n "$uri" ] || { echo "env: no Debian mirror found in /etc/apt; set SKINFEM_DEBIAN_MIRROR" >&2; return 1; }
  echo "$uri"
}
