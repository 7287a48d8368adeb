from glob import glob

from setuptools import find_packages, setup

package_name = 'smc_arm_controller'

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
    description='Dynamic sliding-mode control of the 3-DOF arm (Ge et al. 2008, eqs. 13-38) with NTSM, linear-surface, and computed-torque variants.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'arm_controller=smc_arm_controller.node:main',
            'simulate=smc_arm_controller.simulate:main',
        ],
    },
)
