"""Build script of the guidance ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'guidance'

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
    description='Haptic guidance force fields with saturation, watchdog and passivity control.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'guidance_node = guidance.guidance_node:main',
            'guidance_figure = guidance.visualize:main',
        ],
    },
)
