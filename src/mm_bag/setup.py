
from setuptools import find_packages, setup

package_name = 'mm_bag'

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
    description='Recording the suite\'s topics to rosbag2-compatible MCAP bags, reading them back (damaged files included) and replaying them onto DDS.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'record=mm_bag.record:main',
            'play=mm_bag.play:main',
            'tf=mm_bag.tf:main',
        ],
    },
)
