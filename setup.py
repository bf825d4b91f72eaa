"""ament_python build of valve_twin (colcon build) and pip install (make test / make run)."""

from collections import defaultdict
from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'valve_twin'
IMPLEMENTED = {'sim': 'sim_node', 'dyno': 'dyno_node', 'monitor': 'monitor_node',
               'record': 'record_node', 'replay': 'replay_node', 'viz': 'viz_node',
               'tracker': 'tracker_node'}
SCHEMAS = defaultdict(list)         # msg_schemas/<pkg>/msg/<Type>.msg, by directory
for path in sorted(glob('msg_schemas/*/msg/*.msg')):
    SCHEMAS[os.path.dirname(path)].append(path)

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    package_data={PACKAGE: ['nodes/dds/*.xml']},     # the loopback Fast DDS profile
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml'))),
        (f'share/{PACKAGE}/launch', sorted(glob('launch/*.launch.py'))),
        (f'share/{PACKAGE}/foxglove', sorted(glob('foxglove/*.json'))),
    ] + [(f'share/{PACKAGE}/{directory}', files) for directory, files in SCHEMAS.items()],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='valve_twin developers',
    maintainer_email='valve-twin@example.org',
    description='Digital twin of a hydraulic shock-absorber pressure-relief valve',
    license='Apache-2.0',
    python_requires='>=3.11',
    entry_points={
        'console_scripts': [f'{PACKAGE.replace("_", "-")} = {PACKAGE}.cli:main'] + [
            f'{node} = {PACKAGE}.nodes.{module}:main' for node, module in IMPLEMENTED.items()
        ],
    },
)
