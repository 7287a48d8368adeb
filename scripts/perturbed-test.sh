#!/usr/bin/env bash
# The test suite with the physics perturbed (tests/perturb/sitecustomize.py): every base and
# joint start moved by MM_PERTURB (default 1e-9) and PyBullet's solver iterations set to
# MM_PERTURB_ITERATIONS (default 60; the simulator uses 50). A physics assertion whose margin
# hinges on the last bits of one CPU fails here. Arguments go to pytest.
set -eo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
export MM_PERTURB="${MM_PERTURB:-1e-9}" MM_PERTURB_ITERATIONS="${MM_PERTURB_ITERATIONS:-60}"
export PYTHONPATH="$PWD/tests/perturb${PYTHONPATH:+:$PYTHONPATH}"
exec python -m pytest "$@"
