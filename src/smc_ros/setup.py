
from setuptools import find_packages, setup

package_name = 'smc_ros'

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
    description='Node plumbing shared by the suite\'s rclpy nodes: parameter binding with descriptors, QoS profiles and wire subscriptions, the controller node base class (watchdog, time base, ~/state), process start and exit.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
