from setuptools import find_packages, setup

package_name = 'cpt_vision'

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
    description='Source-Verification of cpt: fuzzy colour segmentation of camera images.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt_source_verification_node = cpt_vision.nodes.source_verification_node:main',
        ],
    },
)
