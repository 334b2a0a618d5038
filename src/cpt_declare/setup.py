from setuptools import find_packages, setup

package_name = 'cpt_declare'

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
    description='Declare-Source of cpt: SIZ_T (Li et al.), the JOE 2005 rule and a refined declarator.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpt_declare_source_node = cpt_declare.nodes.declare_source_node:main',
        ],
    },
)
