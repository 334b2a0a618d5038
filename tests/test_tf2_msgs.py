"""tf2_msgs/TFMessage from the interfaces build: the real Jazzy type, never shadowing an installed one."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: RIHS01 hash of tf2_msgs/msg/TFMessage in ROS 2 Jazzy: DDS peers running a real ROS match only on it
JAZZY_TFMESSAGE_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def test_tfmessage_is_the_jazzy_type_and_bags_can_store_it():
    from tf2_msgs.msg import TFMessage

    from cpt_bag import schema

    assert TFMessage.__module__.startswith("tf2_msgs.msg")
    assert schema.type_hash("tf2_msgs/msg/TFMessage") == JAZZY_TFMESSAGE_HASH
    text = schema.definition("tf2_msgs/msg/TFMessage")
    assert text.startswith("geometry_msgs/TransformStamped[] transforms\n") and "MSG: geometry_msgs/Transform\n" in text


def test_the_vendored_package_is_hidden_from_colcon_and_built_only_when_missing(tmp_path):
    vendor = ROOT / "vendor" / "tf2_msgs"
    assert (vendor / "COLCON_IGNORE").exists()  # a ROS install's own tf2_msgs is never overlaid
    # with tf2_msgs importable the script leaves it alone (it does not rebuild or reinstall it)
    out = subprocess.run(["bash", "-c", f'source <(sed -n "/^tf2_check=/,/^fi$/p" {ROOT}/scripts/build_interfaces.sh '
                          f'| sed "s|build_pkg|echo would build|"); true'],
                         capture_output=True, text=True, env={"venv": str(ROOT / ".venv"), "PATH": "/usr/bin:/bin"})
    assert "tf2_msgs is installed: using it" in out.stdout, out.stdout + out.stderr
