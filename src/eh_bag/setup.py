"""ament_python build of eh_bag: executables go to lib/eh_bag (see setup.cfg)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'eh_bag'

setup(
    name=PACKAGE,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EH tracking stack developers',
    maintainer_email='dev@eh-harvester.example',
    description='Recording of EH runs to rosbag2 MCAP bags, and offline analysis, recovery and replay (eh-bag).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['recorder_node = eh_bag.recorder_node:main', 'eh-bag = eh_bag.cli:main'],
    },
)
