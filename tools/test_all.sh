#!/usr/bin/env bash
# The whole test suite (what CI runs): the Rust workspace, then the Python package built with
# `pip install ./python` into a fresh virtualenv and tested with pytest against the CLI.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo test --workspace --locked

venv="${ISOSCOPE_TEST_VENV:-target/python-test-venv}"
rm -rf "$venv"
python3 -m venv "$venv"
start=$(date +%s)
"$venv/bin/pip" install --quiet --disable-pip-version-check "./python[test]"
echo "python: pip install ./python in $(( $(date +%s) - start )) s"
# The CLI that `cargo test` built, for the tests that compare the package with it.
ISOSCOPE_CLI="${ISOSCOPE_CLI:-$PWD/target/debug/isoscope}" "$venv/bin/pytest" -q python/tests
