from setuptools import find_packages, setup

package_name = 'cpt_viz'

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
    description='Visualisation of cpt: TF, markers of the mission and the simulated plume, read-only.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt_viz_node = cpt_viz.nodes.viz_node:main',
        ],
    },
)
