"""ament_python build of eh_bringup: executables go to lib/eh_bringup (see setup.cfg)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'eh_bringup'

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
        (f'share/{PACKAGE}/systemd', glob('systemd/*.service')),
        (f'share/{PACKAGE}/urdf', glob('urdf/*.urdf')),
        (f'share/{PACKAGE}/ros2_control', glob('ros2_control/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EH tracking stack developers',
    maintainer_email='dev@eh-harvester.example',
    description='Bringup of the EH tracking loop: offline closed loop (eh-sim), multi-process bringup, launch files, presets, benchmarks.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'eh-sim = eh_bringup.offline:main',
            'eh-bringup = eh_bringup.bringup:main',
            'container = eh_bringup.container:main',
            'robot_description_publisher = eh_bringup.robot_description_publisher:main',
        ],
    },
)
