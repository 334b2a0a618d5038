from setuptools import find_packages, setup

package_name = 'cpt_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['fastdds_profile.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='cpt developers',
    maintainer_email='cpt-dev@example.org',
    description='The cpt node kit: parameters, bounds, QoS, topics, wire forms, codecs, diagnostics, lockstep gate.',
    license='Apache-2.0',
)
