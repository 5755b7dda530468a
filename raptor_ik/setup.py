"""Package setup for raptor_ik (ament_python; also installable with pip -e)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'raptor_ik'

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
    zip_safe=False,
    maintainer='Raptor stack maintainers',
    maintainer_email='raptor-stack@users.noreply.github.com',
    description=(
        'Forward kinematics, Jacobians and inverse-kinematics solvers for rate teleoperation, '
        'and the dls_ik and pose_mover nodes.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'dls_ik = raptor_ik.dls_ik_node:main',
            'pose_mover = raptor_ik.pose_mover_node:main',
        ],
    },
)
