"""Package setup for raptor_description (ament_python; also installable with pip -e)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'raptor_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Raptor stack maintainers',
    maintainer_email='raptor-stack@users.noreply.github.com',
    description=(
        'Kraft Raptor arm parameters (single YAML source of truth), generated URDF, '
        'the robot_description publisher and the /tf state publisher.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'robot_description_publisher = raptor_description.robot_description_node:main',
            'state_publisher = raptor_description.state_publisher_node:main',
            'raptor_urdf_generate = raptor_description.urdf_gen:main',
        ],
    },
)
