
import os

from setuptools import find_packages, setup

package_name = 'mm_analysis'
# The 3D page's script (report --html), built by scripts/setup.sh with npm where it can.
BUNDLE = 'web/viewer.bundle.js'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *([('share/' + package_name + '/web', [BUNDLE])] if os.path.exists(BUNDLE) else []),
    ],
    install_requires=['setuptools'],
    # `study --backend ray` only (requirements/study.txt); the nodes never import it.
    extras_require={'ray': ['ray==2.60.0']},
    zip_safe=True,
    maintainer='mm-smc maintainers',
    maintainer_email='maintainers@mm-smc.dev',
    description='Analysis of runs: the tracking report of a bag (metrics, per-axis plots) and the Monte Carlo robustness study of the laws.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'report=mm_analysis.report:main',
            'study=mm_analysis.study:main',
        ],
    },
)
