"""Package setup for raptor_bringup_scripts (ament_python; also installable with pip -e)."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'raptor_bringup_scripts'
GRAPH_SCRIPTS = ('sim', 'hil', 'topside', 'rov', 'record', 'replay')

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (
            'share/' + package_name + '/config',
            glob('config/*.yaml') + glob('config/*.json') + glob('config/*.xml'),
        ),
        # The graph scripts and their library: `source install/setup.bash`, then run
        # install/share/raptor_bringup_scripts/sim.sh (lib/graph.sh finds the installed nodes).
        ('share/' + package_name, [f'{name}.sh' for name in GRAPH_SCRIPTS]),
        ('share/' + package_name + '/lib', glob('lib/*.sh') + glob('lib/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Raptor stack maintainers',
    maintainer_email='raptor-stack@users.noreply.github.com',
    description='Shell scripts that start the Raptor graphs, MCAP '
    'recorder and replay, scenario runner and reports.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mcap_record = raptor_bringup_scripts.recording.mcap_record_node:main',
            'raptor_composed = raptor_bringup_scripts.composed_node:main',
            'mcap_replay = raptor_bringup_scripts.recording.mcap_replay_node:main',
            'raptor_report = raptor_bringup_scripts.reports.report:main',
            'raptor_bag_repair = raptor_bringup_scripts.recording.bag_repair:main',
            'tether_relay = raptor_bringup_scripts.tether.tether_relay_node:main',
            'live_view = raptor_bringup_scripts.live.live_view_node:main',
        ],
    },
)
