"""ament_python build of eh_msgs_py: executables go to lib/eh_msgs_py (see setup.cfg)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'eh_msgs_py'

setup(
    name=PACKAGE,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.xml')),
        (f'share/{PACKAGE}/launch', glob('launch/*.launch.*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='EH tracking stack developers',
    maintainer_email='dev@eh-harvester.example',
    description='Contract of the EH tracking stack: topics, message types, units, QoS, rates, conversions and validation.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
