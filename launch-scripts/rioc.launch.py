"""ROS 2 launch file for the rioc node, for users with `ros2 launch`.

    ros2 launch launch-scripts/rioc.launch.py params_file:=config/node.yaml

`rioc` is a plain executable (not an ament package), so it is started with
ExecuteProcess; put it on PATH (cargo install --path .) or pass rioc:=/path/to/rioc.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("rioc", default_value="rioc",
                              description="path of the rioc executable"),
        DeclareLaunchArgument("params_file", default_value="config/node.yaml",
                              description="ROS 2 parameter file of the node"),
        DeclareLaunchArgument("joint_states", default_value="joint_states",
                              description="JointState topic to identify from"),
        ExecuteProcess(
            cmd=[
                LaunchConfiguration("rioc"), "node", "--ros-args",
                "--params-file", LaunchConfiguration("params_file"),
                "-r", ["joint_states:=", LaunchConfiguration("joint_states")],
            ],
            output="screen",
            sigterm_timeout="15",
        ),
    ])
