from setuptools import find_packages, setup

package_name = 'mm_tools'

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
    description="The shared helpers of the suite's command-line tools (no rclpy, no project import): argument parsing with one-line errors, CSV, figures, Markdown tables.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
