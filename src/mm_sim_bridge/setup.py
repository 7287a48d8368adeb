from glob import glob

from setuptools import find_packages, setup

package_name = 'mm_sim_bridge'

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
    description='PyBullet simulator node of a mobile manipulator, closing the loop with the controllers over DDS (lockstep or real time).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim=mm_sim_bridge.sim_node:main',
        ],
    },
)
