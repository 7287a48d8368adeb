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
    description='PyBullet mobile-manipulator simulator node closing the loop over DDS, plus MCAP recording, replay, reporting and the demo.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim=mm_sim_bridge.sim_node:main',
            'record=mm_sim_bridge.record:main',
            'report=mm_sim_bridge.report:main',
            'play=mm_sim_bridge.play:main',
            'demo=mm_sim_bridge.demo:main',
            'study=mm_sim_bridge.study:main',
        ],
    },
)
