#!/usr/bin/env bash
# Fetches (once) HEBI's C library, libhebi, from the hebi-py wheel on PyPI into target/libhebi and
# prints the path of the shared library. HEBI's licence is proprietary: the library is fetched at
# test time and never committed. Safe to call from parallel tests.
#
# The wheel's libhebi.so, .so.2 and .so.2.27 are small text files naming the link target, not
# symlinks, so the real library is loaded by its full versioned name.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
version="${FOOTFALL_HEBI_PY_VERSION:-2.16.1}"
lib_name="${FOOTFALL_LIBHEBI_NAME:-libhebi.so.2.27.0}"
dir="${FOOTFALL_LIBHEBI_DIR:-$root/target/libhebi}"
mkdir -p "$dir"
exec 9>"$dir.lock"
flock 9
if [ ! -f "$dir/.ready" ]; then
  python="$("$root/tools/py-venv.sh")"
  rm -rf "$dir/wheel" "$dir/$lib_name"
  "$python" -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
    --platform manylinux_2_35_x86_64 "hebi-py==$version" -d "$dir/wheel" >&2
  "$python" - "$dir" "$lib_name" <<'PY'
import glob, sys, zipfile
out, name = sys.argv[1], sys.argv[2]
wheel = glob.glob(f"{out}/wheel/hebi_py-*.whl")[0]
with zipfile.ZipFile(wheel) as z:
    member = f"hebi/lib/{name}"
    with z.open(member) as src, open(f"{out}/{name}", "wb") as dst:
        dst.write(src.read())
PY
  rm -rf "$dir/wheel"
  touch "$dir/.ready"
fi
echo "$dir/$lib_name"
