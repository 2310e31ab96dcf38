"""ament_python build of eh_reference: executables go to lib/eh_reference (see setup.cfg)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'eh_reference'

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
    description='Chen-attractor reference publisher (eq. 10) with exact derivatives to fourth order, smooth engagement and test profiles.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['reference_node = eh_reference.node:main'],
    },
)
