from setuptools import find_packages, setup

package_name = 'cpt_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    package_data={package_name: ['**/*.yaml']},
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='cpt developers',
    maintainer_email='cpt-dev@example.org',
    description='cpt command line, graph launcher, in-process mission runner, Monte Carlo, bag record/replay, scenarios.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt = cpt_bringup.cli.main:main',
            'cpt_relay_node = cpt_bringup.nodes.relay_node:main',
            'cpt_recorder_node = cpt_bringup.nodes.recorder_node:main',
            'cpt_foxglove_bridge_node = cpt_bringup.nodes.foxglove_bridge_node:main',
            'cpt_live_view_node = cpt_bringup.nodes.live_view_node:main',
            'cpt_composed_node = cpt_bringup.composed:main',
        ],
    },
)
