from setuptools import find_packages, setup

package_name = 'cpt_sim'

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
    description='Simulator of cpt: Farrell filament plume, stochastic flow field, vehicle, sensors, camera.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt_sim_node = cpt_sim.nodes.sim_node:main',
        ],
    },
)
