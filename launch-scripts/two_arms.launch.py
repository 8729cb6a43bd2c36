"""ROS 2 launch file: one rioc node per arm, each in its own namespace.

    ros2 launch launch-scripts/two_arms.launch.py params_file:=config/node.yaml

Starts `rioc node` twice, with `__ns:=/left` and `__ns:=/right`. Every default name of the
node is relative or private, so each node reads `<ns>/joint_states` and publishes
`<ns>/rioc/cost_weights`, `<ns>/rioc/subject_weights`, ... and serves
`<ns>/rioc/reset_subject`; `/diagnostics` is shared, each status named by the node's fully
qualified name (`/left/rioc: identification`). The same pattern scales to one node per arm
or per person anywhere on the DDS domain (other machines included): give each a namespace.
`rioc` is a plain executable: put it on PATH (cargo install --path .) or pass rioc:=PATH.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration

ARMS = ["left", "right"]


def generate_launch_description():
    actions = [
        DeclareLaunchArgument("rioc", default_value="rioc",
                              description="path of the rioc executable"),
        DeclareLaunchArgument("params_file", default_value="config/node.yaml",
                              description="ROS 2 parameter file of both nodes"),
    ]
    for arm in ARMS:
        actions.append(ExecuteProcess(
            cmd=[LaunchConfiguration("rioc"), "node", "--ros-args",
                 "--params-file", LaunchConfiguration("params_file"),
                 "-r", f"__ns:=/{arm}"],
            name=f"rioc_{arm}",
            output="screen",
            sigterm_timeout="15",
        ))
    return LaunchDescription(actions)
