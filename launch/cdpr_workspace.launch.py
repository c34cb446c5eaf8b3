"""Launch cdpr_workspace_node with a parameters file.

    ros2 launch cdpr_workspace cdpr_workspace.launch.py
    ros2 launch cdpr_workspace cdpr_workspace.launch.py params_file:=my_params.yaml pose_topic:=/mocap/pose
    ros2 launch cdpr_workspace cdpr_workspace.launch.py lifecycle:=true use_sim_time:=true

Arguments: params_file (default: the installed config/node_params.yaml), pose_topic (remapped onto
platform_pose), namespace, use_sim_time, lifecycle (true: a managed node, to be configured and activated).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node

from launch import LaunchDescription

PACKAGE = "cdpr_workspace"
EXECUTABLE = "cdpr-workspace-node"
NODE_NAME = "cdpr_workspace_node"


def generate_launch_description():
    params_file = LaunchConfiguration("params_file")
    use_sim_time = LaunchConfiguration("use_sim_time")
    common = dict(
        package=PACKAGE,
        executable=EXECUTABLE,
        name=NODE_NAME,
        namespace=LaunchConfiguration("namespace"),
        parameters=[params_file, {"use_sim_time": use_sim_time}],
        remappings=[("platform_pose", LaunchConfiguration("pose_topic"))],
        output="screen",
    )
    lifecycle = LaunchConfiguration("lifecycle")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=os.path.join(
            get_package_share_directory(PACKAGE), "config", "node_params.yaml"),
            description="ros__parameters file of cdpr_workspace_node"),
        DeclareLaunchArgument("pose_topic", default_value="platform_pose",
                              description="topic of the platform pose (geometry_msgs/PoseStamped)"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the node"),
        DeclareLaunchArgument("use_sim_time", default_value="false", description="use /clock (bag play --clock)"),
        DeclareLaunchArgument("lifecycle", default_value="false", description="run as a managed (lifecycle) node"),
        Node(condition=UnlessCondition(lifecycle), **common),
        LifecycleNode(condition=IfCondition(lifecycle), arguments=["--lifecycle"], **common),
    ])
