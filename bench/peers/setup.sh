#!/usr/bin/env bash
# Creates bench/peers/.venv with PPOPT and the sub-solvers Tessera is compared against.
# Idempotent: re-running only installs what is missing. Only PyPI is needed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
py="$venv/bin/python"

# ppopt 1.6.x; cvxopt provides the GLPK LP solver, daqp the QP solver (both chosen explicitly in
# ppopt_run.py). Pinned to the versions this was measured with; override with PPOPT_VERSION.
ppopt_version="${PPOPT_VERSION:-1.6.12}"
if ! "$py" -c "import ppopt, cvxopt, daqp, numpy" >/dev/null 2>&1 \
    || [ "$("$py" -c 'import importlib.metadata as m; print(m.version("ppopt"))' 2>/dev/null)" != "$ppopt_version" ]; then
    "$py" -m pip install --quiet --disable-pip-version-check \
        "ppopt==$ppopt_version" cvxopt daqp numpy
fi

"$py" - <<'PY'
import importlib.metadata as m
for pkg in ("ppopt", "cvxopt", "daqp", "numpy", "scipy"):
    try:
        print(f"{pkg} {m.version(pkg)}")
    except m.PackageNotFoundError:
        print(f"{pkg} (not installed)")
from cvxopt import glpk  # noqa: F401  (fails if cvxopt was built without GLPK)
import daqp  # noqa: F401
print("ok: glpk (cvxopt) and daqp importable")
PY
