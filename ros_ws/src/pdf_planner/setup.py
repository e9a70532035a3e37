"""ament_python package of the PDF-guided AUV path planner: core math and ROS 2 nodes."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'pdf_planner'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml') + glob('config/*.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PDF planner maintainers',
    maintainer_email='maintainers@pdf-planner.dev',
    description='PDF-guided path planning for fleets of AUVs on ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'current_field = pdf_planner.nodes.current_field:main',
            'mixture_optimizer = pdf_planner.nodes.mixture_optimizer:main',
            'planner = pdf_planner.nodes.planner:main',
            'planner_group = pdf_planner.nodes.planner_group:main',
            'recorder = pdf_planner.nodes.recorder:main',
            'replay = pdf_planner.nodes.replay:main',
            'simulator = pdf_planner.nodes.simulator:main',
            'visualizer = pdf_planner.nodes.visualizer:main',
        ],
    },
)
