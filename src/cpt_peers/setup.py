from setuptools import find_packages, setup

package_name = 'cpt_peers'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='cpt developers',
    maintainer_email='cpt-dev@example.org',
    description='Peer plume-tracing strategies of cpt: surge-cast, surge-spiral, infotaxis, particle filter.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt_surge_cast_node = cpt_peers.nodes.surge_cast_node:main',
            'cpt_surge_spiral_node = cpt_peers.nodes.surge_spiral_node:main',
            'cpt_infotaxis_node = cpt_peers.nodes.infotaxis_node:main',
            'cpt_particle_filter_node = cpt_peers.nodes.particle_filter_node:main',
        ],
    },
)
