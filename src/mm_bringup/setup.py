
from setuptools import find_packages, setup

package_name = 'mm_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/layouts', ['layouts/mm_smc.json']),
        ('share/' + package_name + '/config', ['config/live.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mm-smc maintainers',
    maintainer_email='maintainers@mm-smc.dev',
    description='The paper\'s scenario end to end: the demo supervisor starting the simulator, both controllers and the recorder, then the report; the process helpers it and the tests use.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'demo=mm_bringup.demo:main',
            'live=mm_bringup.live:main',
        ],
    },
)
