# Sourced by the test command and the scripts that run Python: creates (once per change of
# tests/requirements.txt) the tests' own virtual environment under target/test-venv with exactly
# the pinned packages, and puts it first on PATH, so `python3`, `colcon` and `cargo-ament-build`
# are the environment's and a package present only on this machine's Python cannot be used.
# Exports SUITE_PYTHON (the Rust tests run Python through it).
suite_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
suite_venv="$suite_root/target/test-venv"
suite_req="$suite_root/tests/requirements.txt"
suite_stamp="$suite_venv/.requirements.sha256"
if [ ! -x "$suite_venv/bin/python3" ] || [ "$(sha256sum <"$suite_req")" != "$(cat "$suite_stamp" 2>/dev/null)" ]; then
  echo "python_env: creating $suite_venv from tests/requirements.txt" >&2
  rm -rf "$suite_venv"
  python3 -m venv "$suite_venv" || { echo "error: python3 -m venv failed (Python 3 with the venv module is needed)" >&2; return 2; }
  "$suite_venv/bin/python3" -m pip install --quiet --disable-pip-version-check --require-virtualenv --no-deps -r "$suite_req" \
    || { echo "error: pip could not install tests/requirements.txt into $suite_venv" >&2; rm -rf "$suite_venv"; return 2; }
  # --no-deps installs exactly the pinned list; pip check proves nothing it needs is missing.
  "$suite_venv/bin/python3" -m pip check --disable-pip-version-check >&2 \
    || { echo "error: tests/requirements.txt is incomplete (pip check above)" >&2; rm -rf "$suite_venv"; return 2; }
  sha256sum <"$suite_req" >"$suite_stamp"
fi
export VIRTUAL_ENV="$suite_venv"
export PATH="$suite_venv/bin:$PATH"
export SUITE_PYTHON="$suite_venv/bin/python3"
unset PYTHONHOME PYTHONPATH
