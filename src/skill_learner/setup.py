"""Build script of the skill_learner ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'skill_learner'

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
    description=('NN and epsilon-SVR skill learners trained from recorded bags, '
                 'with a 100 Hz command stream.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'skill_learner_node = skill_learner.learner_node:main',
        ],
    },
)
