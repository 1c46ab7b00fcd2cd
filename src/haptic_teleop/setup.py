"""Build script of the haptic_teleop ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'haptic_teleop'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Skill Transfer Maintainers',
    maintainer_email='skill-transfer@example.org',
    description=('Simulated Phantom Omni with human hand models, workspace mapping, bag '
                 'recording, replay and demo import.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'omni_device_node = haptic_teleop.omni_device_node:main',
            'workspace_mapper_node = haptic_teleop.workspace_mapper_node:main',
            'bag_recorder_node = haptic_teleop.bag_recorder_node:main',
            'bag_player_node = haptic_teleop.bag_player_node:main',
            'demo_import = haptic_teleop.demo_import:main',
            'make_expert_bags = haptic_teleop.make_expert_bags:main',
        ],
    },
)
