#!/usr/bin/env sh
# The Python package's tests: a virtual environment (.venv at the repository's root, made if
# missing), the package built from this folder with its test extras, then pytest. Run from
# anywhere; the README's test command calls it after the Rust tests (which build the
# `vibrobox` command line the tests compare with).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
py="${VIBROBOX_VENV:-$root/.venv}"
if [ ! -x "$py/bin/python" ]; then
  python3 -m venv "$py"
fi
"$py/bin/pip" install --quiet --disable-pip-version-check "$here[test]"
# The command line the tests compare with (built by `cargo test --release` already).
cargo build --release --quiet --manifest-path "$root/Cargo.toml"
cd "$here"
exec "$py/bin/python" -m pytest -q tests "$@"
