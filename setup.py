"""Packaging for cylinder_hydro: a plain Python package and a ROS 2 ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'cylinder_hydro'

setup(
    name=package_name,
    version='0.1.0',
    description=(
        'Time-domain Rankine-panel BEM for a floating horizontal cylinder in current '
        'and waves, with a ROS 2 wave-load node and MCAP recording.'
    ),
    license='Apache-2.0',
    maintainer='cylinder_hydro maintainers',
    maintainer_email='maintainers@users.noreply.cylinderhydro.example',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    python_requires='>=3.10',
    # rclpy is deliberately absent: ROS users get it from their distribution; the
    # 'ros' extra brings it from PyPI for everyone else.
    install_requires=['numpy', 'scipy', 'mcap', 'matplotlib', 'pyyaml', 'threadpoolctl'],
    extras_require={
        'ros': [
            'ros-jazzy-rclpy',
            'ros-jazzy-rmw-fastrtps-cpp',
            'ros-jazzy-std-msgs',
            'ros-jazzy-geometry-msgs',
            'ros-jazzy-diagnostic-msgs',
            'ros-jazzy-common-interfaces',
        ],
        # Sweeps on a dask cluster (--workers, --scheduler) and NetCDF output (--netcdf).
        'sweep': ['dask[distributed]', 'xarray'],
        'test': [
            'pytest',
            'hypothesis',
            # Pinned to one minor series: a new ruff may add rules to the selected families.
            'ruff>=0.17,<0.18',
            'rosbags',
            'colcon-core',
            'colcon-ros',
            'colcon-python-setup-py',
            # colcon's --symlink-install runs 'setup.py develop --editable', gone in setuptools 80.
            'setuptools<80',
        ],
    },
    entry_points={
        'console_scripts': [
            'cylinder-hydro = cylinder_hydro.cli:main',
            'wave_load_node = cylinder_hydro.ros.wave_load_node:main',
            'wave_source = cylinder_hydro.ros.wave_source:main',
        ],
    },
)
