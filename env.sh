# Source this file (from the repository root or anywhere): `source env.sh`.
# It activates the project's venv and sets what ROS 2 from wheels needs: the ament index
# (AMENT_PREFIX_PATH), the shared libraries of the ROS wheels (LD_LIBRARY_PATH, so that the
# wheels' bootstrapper does not re-exec every Python process), the RMW, and localhost-only DDS.
_fxtsmc_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_fxtsmc_venv="${_fxtsmc_root}/.venv"
if [ ! -x "${_fxtsmc_venv}/bin/python" ]; then
    echo "env.sh: ${_fxtsmc_venv} does not exist yet; run 'make test' or 'make demo' first" >&2
    return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="${_fxtsmc_venv}"
case ":${PATH}:" in *":${_fxtsmc_venv}/bin:"*) ;; *) export PATH="${_fxtsmc_venv}/bin:${PATH}" ;; esac
export AMENT_PREFIX_PATH="${_fxtsmc_venv}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}"
_fxtsmc_site="${_fxtsmc_venv}/lib/python3.12/site-packages"
_fxtsmc_ld="${_fxtsmc_venv}/lib"
for _d in "${_fxtsmc_site}"/ros_*.libs; do [ -d "$_d" ] && _fxtsmc_ld="${_fxtsmc_ld}:${_d}"; done
export LD_LIBRARY_PATH="${_fxtsmc_ld}${LD_LIBRARY_PATH:+:${LD_LIBRARY_PATH}}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset _fxtsmc_root _fxtsmc_venv _fxtsmc_site _fxtsmc_ld _d
