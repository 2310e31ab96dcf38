"""ament_python build of eh_live: executables go to lib/eh_live (see setup.cfg)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'eh_live'

setup(
    name=PACKAGE,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EH tracking stack developers',
    maintainer_email='dev@eh-harvester.example',
    description='Live watching of the EH loop: its decimated views over the Foxglove WebSocket protocol (eh-live).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['eh-live = eh_live.cli:main'],
    },
)
