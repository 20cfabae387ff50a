# Source this file (from the repository root or anywhere): `source env.sh`.
# It activates the project's venv, sets what ROS 2 from wheels needs (the shared libraries of
# the ROS wheels, so that their bootstrapper does not re-exec every Python process; the RMW;
# DDS on the loopback only), and sources the colcon workspace ros2_ws/install
# (AMENT_PREFIX_PATH, PYTHONPATH, PATH). Where no `ros2` command exists, ours is put at the end of PATH;
# where no tf2_msgs is found, ours (ros2_ws/interfaces) at the end of the paths.
_fxtsmc_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_fxtsmc_venv="${_fxtsmc_root}/.venv"
_fxtsmc_install="${_fxtsmc_root}/ros2_ws/install"
if [ ! -x "${_fxtsmc_venv}/bin/python" ] || [ ! -f "${_fxtsmc_install}/local_setup.sh" ]; then
    echo "env.sh: ${_fxtsmc_venv} or ${_fxtsmc_install} does not exist yet; run 'make build' first" >&2
    return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="${_fxtsmc_venv}"
case ":${PATH}:" in *":${_fxtsmc_venv}/bin:"*) ;; *) export PATH="${_fxtsmc_venv}/bin:${PATH}" ;; esac
case ":${AMENT_PREFIX_PATH:-}:" in *":${_fxtsmc_venv}:"*) ;; *)
    export AMENT_PREFIX_PATH="${_fxtsmc_venv}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}" ;; esac
_fxtsmc_ld="${_fxtsmc_venv}/lib"
for _d in "${_fxtsmc_venv}"/lib/python3.12/site-packages/ros_*.libs; do [ -d "$_d" ] && _fxtsmc_ld="${_fxtsmc_ld}:${_d}"; done
case ":${LD_LIBRARY_PATH:-}:" in *":${_fxtsmc_venv}/lib:"*) ;; *)
    export LD_LIBRARY_PATH="${_fxtsmc_ld}${LD_LIBRARY_PATH:+:${LD_LIBRARY_PATH}}" ;; esac
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# Fast DDS on the loopback only, with this checkout's profile (docs/reliability.md);
# FXTSMC_DDS=system before sourcing leaves Fast DDS to the environment (a profile of your own).
if [ "${FXTSMC_DDS:-loopback}" != system ]; then
    export FASTRTPS_DEFAULT_PROFILES_FILE="${_fxtsmc_install}/fxtsmc_node/lib/python3.12/site-packages/fxtsmc_node/fxtsmc_loopback.xml"
fi
COLCON_CURRENT_PREFIX="${_fxtsmc_install}" . "${_fxtsmc_install}/local_setup.sh"
# Interface packages no ROS install provides here (tf2_msgs, built by `make build` from
# ros2_ws/interfaces): at the end of the paths, and only where AMENT_PREFIX_PATH has no other
# tf2_msgs, so that a ROS install's own (sourced before or after this file) always wins.
_fxtsmc_fallback="${_fxtsmc_install}/fallback/tf2_msgs"
if [ -d "${_fxtsmc_fallback}" ] && \
        ! sh "${_fxtsmc_root}/ros2_ws/interfaces/ament_prefix_of.sh" tf2_msgs >/dev/null; then
    case ":${AMENT_PREFIX_PATH}:" in *":${_fxtsmc_fallback}:"*) ;; *)
        export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH}:${_fxtsmc_fallback}"
        export PYTHONPATH="${PYTHONPATH:+${PYTHONPATH}:}${_fxtsmc_fallback}/lib/python3.12/site-packages"
        export LD_LIBRARY_PATH="${LD_LIBRARY_PATH}:${_fxtsmc_fallback}/lib" ;; esac
fi
# The same numbers on every x86-64 machine (docs/portable_numbers.md): numpy's baseline kernels and
# libm's SSE2 variants, in force before any process starts. FXTSMC_ARITHMETIC=native before sourcing
# leaves the machine's own (other digits on other CPUs).
eval "$("${_fxtsmc_venv}/bin/python" -m fxtsmc_arithmetic.pinning --shell)"
if ! command -v ros2 >/dev/null 2>&1; then
    export PATH="${PATH}:${_fxtsmc_install}/ros2cli-fallback"
fi
unset _fxtsmc_root _fxtsmc_venv _fxtsmc_install _fxtsmc_ld _d _fxtsmc_fallback
