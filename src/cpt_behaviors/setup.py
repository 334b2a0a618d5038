from setuptools import find_packages, setup

package_name = 'cpt_behaviors'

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
    description='Subsumption behaviors of cpt: Find-Plume, Maintain-Plume (Track-In/Track-Out), Reacquire-Plume, Construct-Plume-Map, Avoid-Obstacle, arbiter.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt_find_plume_node = cpt_behaviors.nodes.find_plume_node:main',
            'cpt_maintain_plume_node = cpt_behaviors.nodes.maintain_plume_node:main',
            'cpt_reacquire_plume_node = cpt_behaviors.nodes.reacquire_plume_node:main',
            'cpt_plume_map_node = cpt_behaviors.nodes.plume_map_node:main',
            'cpt_avoid_obstacle_node = cpt_behaviors.nodes.avoid_obstacle_node:main',
            'cpt_arbiter_node = cpt_behaviors.nodes.arbiter_node:main',
            'cpt_geofence_node = cpt_behaviors.nodes.geofence_node:main',
        ],
    },
)
