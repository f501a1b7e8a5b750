from setuptools import find_packages, setup

package_name = 'nftsmc_analysis'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='NFTSMC maintainers',
    maintainer_email='maintainers@nftsmc.invalid',
    description='Analysis of NFTSMC runs: bags, traces, metrics and figures.',
    license='Apache-2.0',
)
