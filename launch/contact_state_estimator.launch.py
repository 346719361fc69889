r"""Launch contact_state_estimator beside a force/torque driver (a real ROS 2 Jazzy install).

    ros2 launch contact_state_estimator contact_state_estimator.launch.py \\
        params_file:=/path/to/params.yaml wrench_topic:=/ft_sensor/wrench namespace:=arm \\
        task_file:=block_in_corner.yaml

Every argument is optional: ``params_file`` (a ROS 2 params file, as ``contact_state_tune estimate``
writes), ``task_file`` (a task file; overrides the params file's), ``wrench_topic`` (what ``wrench`` is
remapped to), ``pose_topic`` (the moving part's PoseStamped, for the configuration test), ``namespace``.
"""

from launch import LaunchDescription  # isort: skip (the launch package, not this folder)
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

ARGUMENTS = {
    'params_file': ('', 'ROS 2 params file for the node (empty: none)'),
    'task_file': ('', 'task file (empty: the params file\'s task_file)'),
    'wrench_topic': ('wrench', 'the F/T driver\'s WrenchStamped topic'),
    'pose_topic': ('pose', 'the moving part\'s PoseStamped topic'),
    'namespace': ('', 'namespace of the node'),
}


def _node(context, *args, **kwargs):
    """The node, with the arguments' values (an empty params_file or task_file sets nothing)."""
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    parameters = [value['params_file']] if value['params_file'] else []
    if value['task_file']:
        parameters.append({'task_file': value['task_file']})
    return [Node(package='contact_state_estimator', executable='contact_state_estimator',
                 name='contact_state_estimator', namespace=value['namespace'], output='screen',
                 parameters=parameters,
                 remappings=[('wrench', value['wrench_topic']), ('pose', value['pose_topic'])])]


def generate_launch_description():
    """The arguments, then the node."""
    return LaunchDescription([DeclareLaunchArgument(name, default_value=default, description=text)
                              for name, (default, text) in ARGUMENTS.items()] + [OpaqueFunction(function=_node)])
