from setuptools import find_packages, setup

package_name = 'nftsmc_recorder'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'rosbags', 'mcap'],
    zip_safe=True,
    maintainer='NFTSMC maintainers',
    maintainer_email='maintainers@nftsmc.invalid',
    description='Records the NFTSMC loop to rosbag2 (MCAP), crash-safe; rebuilds killed bags.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = nftsmc_recorder.recorder_node:main',
        ],
    },
)
