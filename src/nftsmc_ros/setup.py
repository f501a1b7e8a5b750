from setuptools import find_packages, setup

package_name = 'nftsmc_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['fastdds_loopback.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', package_name + '/fastdds_loopback.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='NFTSMC maintainers',
    maintainer_email='maintainers@nftsmc.invalid',
    description='ROS 2 glue shared by the NFTSMC nodes.',
    license='Apache-2.0',
)
