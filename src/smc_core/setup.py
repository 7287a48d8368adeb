from setuptools import find_packages, setup

package_name = 'smc_core'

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
    maintainer='mm-smc maintainers',
    maintainer_email='maintainers@mm-smc.dev',
    description='The rclpy-free single definitions of the mobile-manipulator SMC suite: sliding-mode primitives (sat, sig, angle wrap), metrics, parameter specifications, step clock and watchdog, the control-law base class.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
