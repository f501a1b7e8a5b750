from setuptools import find_packages, setup

package_name = 'nftsmc_dashboard'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the page and its assets, and the Foxglove layout, live in the package: found beside the
    # code, from source and from the colcon install alike, and never fetched from a CDN
    package_data={package_name: ['static/*', 'layouts/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'aiohttp', 'foxglove-sdk'],
    zip_safe=False,
    maintainer='NFTSMC maintainers',
    maintainer_email='maintainers@nftsmc.invalid',
    description='A web dashboard of the live NFTSMC loop: live plots and gain controls.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'dashboard = nftsmc_dashboard.main:main',
            'foxglove = nftsmc_dashboard.foxglove_bridge:main',
        ],
    },
)
