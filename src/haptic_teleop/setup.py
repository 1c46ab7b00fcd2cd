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
    description='Simulated Phantom Omni with human hand models, workspace mapping, bag recording, replay and demo import.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
