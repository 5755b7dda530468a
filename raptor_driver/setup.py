"""Package setup for raptor_driver (ament_python; also installable with pip -e)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'raptor_driver'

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
        'RS-485 frame protocol, Bi-Phase Mark line code, serial transport, driver, '
        'arm emulator and sniffer nodes.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'rs485_driver = raptor_driver.rs485_driver_node:main',
            'arm_emulator = raptor_driver.arm_emulator_node:main',
            'serial_sniffer = raptor_driver.serial_sniffer_node:main',
            'link_simulator = raptor_driver.link_sim_cli:main',
        ],
    },
)
