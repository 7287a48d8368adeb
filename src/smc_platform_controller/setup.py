from glob import glob

from setuptools import find_packages, setup

package_name = 'smc_platform_controller'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mm-smc maintainers',
    maintainer_email='maintainers@mm-smc.dev',
    description='Kinematic sliding-mode trajectory tracking of the differential-drive platform (Ge et al. 2008, eqs. 1-12) with singularity-free SMC and Kanayama variants.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'platform_controller=smc_platform_controller.node:main',
            'simulate=smc_platform_controller.simulate:main',
        ],
    },
)
