from glob import glob

from setuptools import find_packages, setup

package_name = 'remove_nav'

# Executable name = node name (DESIGN.md section 3) -> module (with main(args=None)) or
# module:function.
NODES = {
    'husky_sim': 'remove_sim.sim_node',
    'scripted_operator': 'remove_sim.sim_node:operator_main',
    'costmap_builder': 'remove_nav.nodes.costmap_builder',
    'policy': 'remove_nav.nodes.policy',
    'uncertainty_monitor': 'remove_nav.nodes.uncertainty_monitor',
    'language_feedback': 'remove_nav.nodes.language_feedback',
    'operator_console': 'remove_nav.nodes.operator_console',
    'dwa_baseline': 'remove_nav.nodes.dwa_baseline',
}

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'remove_nav': ['models/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.rviz')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
        ('share/' + package_name + '/config/actions', glob('config/actions/*.yaml')),
        ('share/' + package_name + '/config/language', glob('config/language/*')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='remove_nav maintainers',
    maintainer_email='remove-nav@example.org',
    description='RE-MOVE: request help and move on, for ROS 2 Jazzy',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [f'{name} = {target if ":" in target else target + ":main"}'
                            for name, target in NODES.items()]
        + ['remove-nav = remove_nav.commands.cli:main'],
    },
)
