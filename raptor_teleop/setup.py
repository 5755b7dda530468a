"""Package setup for raptor_teleop (ament_python; also installable with pip -e)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'raptor_teleop'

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
    description='Joystick reading, smooth dead zone, joy-to-twist '
    'mapping, scripted joystick and keyboard teleop.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'joy_reader = raptor_teleop.joy_reader_node:main',
            'joy_to_twist = raptor_teleop.joy_to_twist_node:main',
            'joy_script = raptor_teleop.joy_script_node:main',
            'key_teleop = raptor_teleop.key_teleop_node:main',
        ],
    },
)
