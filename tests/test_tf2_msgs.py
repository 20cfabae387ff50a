"""tf2_msgs where no ROS install provides it: ros2_ws/interfaces/tf2_msgs, built by `make build`
with the rosidl wheels into ros2_ws/install/fallback. Its TFMessage is Jazzy's (same type hash),
rclpy serializes it, and a ROS install's own tf2_msgs wins over it, whether sourced before or
after env.sh; the Makefile builds nothing where one is found."""

import os
import subprocess
from pathlib import Path

from rosbags.typesys import Stores, get_typestore

from fxtsmc_bag import layout

ROOT = Path(__file__).resolve().parents[1]
ENV_SH = ROOT / "env.sh"
INSTALL = ROOT / "ros2_ws" / "install"
FALLBACK = INSTALL / "fallback" / "tf2_msgs"
PREFIX_OF = ROOT / "ros2_ws" / "interfaces" / "ament_prefix_of.sh"
# Jazzy's tf2_msgs/msg/TFMessage (RIHS01 over its type description), as Jazzy graphs advertise it
# for /tf; rosbags computes the same from its own Jazzy type store (checked below).
JAZZY_TFMESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def test_tfmessage_type_hash_is_jazzys():
    assert layout.installed_type_hash("tf2_msgs/msg/TFMessage") == JAZZY_TFMESSAGE_HASH
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage") == JAZZY_TFMESSAGE_HASH


def test_tfmessage_definition_names_its_dependencies():
    text = layout.full_message_definition("tf2_msgs/msg/TFMessage", layout.read_installed_msg)
    assert text.startswith("geometry_msgs/TransformStamped[] transforms")
    for dependency in ("geometry_msgs/TransformStamped", "std_msgs/Header", "builtin_interfaces/Time",
                       "geometry_msgs/Transform", "geometry_msgs/Vector3", "geometry_msgs/Quaternion"):
        assert f"\nMSG: {dependency}\n" in text


def test_rclpy_serializes_tfmessage_round_trip():
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    from tf2_msgs.msg import TFMessage

    sent = TFMessage(transforms=[TransformStamped(child_frame_id="link_1")])
    sent.transforms[0].header.frame_id = "base_link"
    sent.transforms[0].transform.translation.z = 0.25
    sent.transforms[0].transform.rotation.w = 1.0
    back = deserialize_message(serialize_message(sent), TFMessage)
    assert back == sent and back.transforms[0].transform.translation.z == 0.25


def _fresh_environment() -> dict:
    """This process's environment less our fallback folder (as a shell that has not sourced env.sh)."""
    env = dict(os.environ)
    for name in ("AMENT_PREFIX_PATH", "PYTHONPATH", "LD_LIBRARY_PATH"):
        kept = [p for p in env.get(name, "").split(os.pathsep) if p and not p.startswith(str(FALLBACK))]
        env[name] = os.pathsep.join(kept)
    return env


def _fake_ros_install(root: Path) -> Path:
    """A prefix that provides tf2_msgs as a ROS install does: in the ament index and on PYTHONPATH."""
    (root / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (root / "share" / "ament_index" / "resource_index" / "packages" / "tf2_msgs").write_text("")
    package = root / "lib" / "python3.12" / "site-packages" / "tf2_msgs"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    return root


def _which_tf2_msgs(env: dict, before: str = "", after: str = "") -> tuple[str, str, str]:
    """(tf2_msgs' __init__.py, its ament prefix, AMENT_PREFIX_PATH) in a bash that runs `before`,
    sources env.sh, then runs `after`."""
    script = (f'{before}\nsource "{ENV_SH}" >/dev/null\n{after}\n'
              'python -c "import tf2_msgs; from ament_index_python.packages import get_package_prefix as p; '
              'print(tf2_msgs.__file__); print(p(\'tf2_msgs\'))"\nprintf "%s\\n" "$AMENT_PREFIX_PATH"')
    result = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    module, prefix, ament_prefix_path = result.stdout.splitlines()
    return module, prefix, ament_prefix_path


def _source_fake(root: Path) -> str:
    """What a ROS install's setup.bash does to the paths, for the fake one."""
    return (f'export AMENT_PREFIX_PATH="{root}${{AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}}"\n'
            f'export PYTHONPATH="{root}/lib/python3.12/site-packages${{PYTHONPATH:+:$PYTHONPATH}}"')


def test_ours_only_where_no_other_tf2_msgs_exists(tmp_path):
    env = _fresh_environment()
    elsewhere = subprocess.run(["sh", str(PREFIX_OF), "tf2_msgs"], env=env,
                               capture_output=True, text=True).stdout.strip()
    module, prefix, ament_prefix_path = _which_tf2_msgs(env)
    if elsewhere:  # a ROS install in the environment these tests run in: its own, and ours not added
        assert prefix == elsewhere and str(FALLBACK) not in ament_prefix_path
    else:  # ours, at the very end of AMENT_PREFIX_PATH
        assert module.startswith(str(FALLBACK)) and prefix == str(FALLBACK)
        assert ament_prefix_path.split(os.pathsep)[-1] == str(FALLBACK)


def test_a_ros_install_sourced_before_env_sh_wins(tmp_path):
    ros = _fake_ros_install(tmp_path / "opt_ros_jazzy")
    module, prefix, ament_prefix_path = _which_tf2_msgs(_fresh_environment(), before=_source_fake(ros))
    assert module == str(ros / "lib" / "python3.12" / "site-packages" / "tf2_msgs" / "__init__.py")
    assert prefix == str(ros) and str(FALLBACK) not in ament_prefix_path


def test_a_ros_install_sourced_after_env_sh_wins(tmp_path):
    ros = _fake_ros_install(tmp_path / "opt_ros_jazzy")
    module, prefix, _ = _which_tf2_msgs(_fresh_environment(), after=_source_fake(ros))
    assert module == str(ros / "lib" / "python3.12" / "site-packages" / "tf2_msgs" / "__init__.py")
    assert prefix == str(ros)


def test_the_makefile_builds_nothing_where_tf2_msgs_is_found(tmp_path):
    ros = _fake_ros_install(tmp_path / "opt_ros_jazzy")
    env = dict(_fresh_environment(), AMENT_PREFIX_PATH=str(ros))
    fallback = tmp_path / "fallback"
    result = subprocess.run(
        ["make", "-C", str(ROOT), "-o", ".venv/.deps", f"FALLBACK={fallback}",
         f"FALLBACK_BUILD={tmp_path / 'fallback_build'}", f"{fallback}/.built"],
        env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"tf2_msgs: {ros} provides it" in result.stdout
    assert not fallback.exists() and not (tmp_path / "fallback_build").exists()


def test_another_checkouts_fallback_is_not_a_ros_install(tmp_path):
    """A tf2_msgs from another fxtsmc checkout's fallback folder (its env.sh sourced before) is
    left out of the question: this checkout still builds and adds its own."""
    other = _fake_ros_install(tmp_path / "other" / "ros2_ws" / "install" / "fallback" / "tf2_msgs")
    ros = _fake_ros_install(tmp_path / "opt_ros_jazzy")
    ask = (lambda path: subprocess.run(["sh", str(PREFIX_OF), "tf2_msgs"], capture_output=True, text=True,
                                       env=dict(os.environ, AMENT_PREFIX_PATH=path)))
    assert ask(str(other)).returncode == 1 and ask(str(other)).stdout == ""
    assert ask(os.pathsep.join([str(other), str(ros)])).stdout.strip() == str(ros)
    if FALLBACK.is_dir():
        _, _, ament_prefix_path = _which_tf2_msgs(_fresh_environment(), before=_source_fake(other))
        assert ament_prefix_path.split(os.pathsep)[-1] == str(FALLBACK)
