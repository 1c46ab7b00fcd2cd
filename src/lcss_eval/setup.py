"""Build script of the lcss_eval ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'lcss_eval'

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
    description=('LCSS, DTW and Frechet evaluation of written trajectories, and the whole '
                 'experiment runner.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'lcss_evaluator_node = lcss_eval.evaluator_node:main',
            'lcss_score = lcss_eval.cli:main',
            'skill_experiment = lcss_eval.experiment:main',
        ],
    },
)
