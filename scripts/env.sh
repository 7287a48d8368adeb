# Source this file (bash) to use the workspace: `source scripts/env.sh`.
# It activates .venv, points ament/CMake at the ROS 2 Jazzy wheels (unless a system Jazzy is
# already sourced) and, unless called with --no-install, sources the colcon install space.
_MM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_MM_VENV="$_MM_ROOT/.venv"
if [[ ! -x "$_MM_VENV/bin/python" ]]; then
  echo "scripts/env.sh: no .venv yet; run scripts/setup.sh (or make setup) first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
VIRTUAL_ENV_DISABLE_PROMPT=1 source "$_MM_VENV/bin/activate"
if [[ "$(cat "$_MM_VENV/.mode" 2>/dev/null)" == wheels ]]; then
  _mm_site="$("$_MM_VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
  export AMENT_PREFIX_PATH="$_MM_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$_MM_VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  # What ros-wheels-bootstrapper would set by re-executing every Python: set it once here.
  _mm_ld="$_MM_VENV/lib"
  for _d in "$_mm_site"/ros_*.libs; do [[ -d "$_d" ]] && _mm_ld="$_mm_ld:$_d"; done
  export LD_LIBRARY_PATH="$_mm_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  unset _mm_site _mm_ld _d
fi
if [[ "${1:-}" != "--no-install" && -f "$_MM_ROOT/install/local_setup.bash" ]]; then
  # shellcheck disable=SC1091
  source "$_MM_ROOT/install/local_setup.bash"
fi
unset _MM_ROOT _MM_VENV
