from glob import glob

from setuptools import find_packages, setup

package_name = 'mm_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/urdf', glob('urdf/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='mm-smc maintainers',
    maintainer_email='maintainers@mm-smc.dev',
    description='The robots as data: the paper\'s mobile manipulator as an installed URDF, generated from the controllers\' single definitions (Table 1 arm, platform geometry).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
