from glob import glob

from setuptools import find_packages, setup

package_name = 'nftsmc_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='NFTSMC maintainers',
    maintainer_email='maintainers@nftsmc.invalid',
    description='Entry points of the NFTSMC stack.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'nftsmc = nftsmc_bringup.cli:main',
            'composed = nftsmc_bringup.composed:main',
        ],
    },
)
