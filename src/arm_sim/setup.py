"""Build script of the arm_sim ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'arm_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['urdf/*.urdf']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/urdf', glob(f'{PACKAGE}/urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Skill Transfer Maintainers',
    maintainer_email='skill-transfer@example.org',
    description=('PyBullet 5-DoF writing arm driven by Cartesian velocity commands, '
                 'with pen, paper and ink trace.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'arm_sim_node = arm_sim.arm_sim_node:main',
        ],
    },
)
