"""ament_python build of eh_controller: executables go to lib/eh_controller (see setup.cfg)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'eh_controller'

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
    description='Integral block control + H-infinity + sliding-mode controller (Loukianov et al. 2009, Sec. III) on a 1 kHz timer, with baselines.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['controller_node = eh_controller.node:main'],
    },
)
