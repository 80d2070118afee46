"""The package as colcon builds and installs it for ROS 2, and its package.xml.

The executables, ament index marker and share files are checked in a colcon install
built from a copy of the working tree, so no build products land in the repository.
"""

import ast
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGE = 'cylinder_hydro'
# Environments, build products and outputs of a working tree; a copied .venv or install/
# would slow the copy and could hand colcon a second cylinder_hydro.
_TOP_LEVEL_SKIPPED = {
    '.git', '.venv', '.venv.lock', 'build', 'install', 'log', 'out',
    '.pytest_cache', '.ruff_cache', '.hypothesis',
}


def _setup_keywords():
    """Return the literal keyword arguments of the setup() call in setup.py, by name."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    calls = [
        node for node in ast.walk(tree)
        if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'setup'
    ]
    assert len(calls) == 1, 'setup.py should call setup() once'
    keywords = {}
    for keyword in calls[0].keywords:
        try:
            keywords[keyword.arg] = ast.literal_eval(keyword.value)
        except ValueError:
            continue  # computed at build time, e.g. find_packages() or glob()
    return keywords


SETUP = _setup_keywords()
CONSOLE_SCRIPTS = [
    entry.split('=')[0].strip() for entry in SETUP['entry_points']['console_scripts']
]


def _ignore_non_sources(directory, names):
    skipped = {n for n in names if n == '__pycache__' or n.endswith('.egg-info')}
    if Path(directory) == REPO:
        skipped |= _TOP_LEVEL_SKIPPED & set(names)
    return skipped


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Build the package with colcon in a fresh workspace and return the workspace root."""
    if importlib.util.find_spec('colcon_core') is None:
        pytest.skip('colcon is not installed (it comes with the test extra)')
    ws = tmp_path_factory.mktemp('colcon_ws')
    shutil.copytree(REPO, ws / 'src' / PACKAGE, ignore=_ignore_non_sources)
    # COLCON_HOME away from ~/.colcon, so no user defaults change the build.
    env = dict(os.environ, COLCON_HOME=str(ws / 'colcon_home'))
    command = [
        sys.executable, '-m', 'colcon', '--log-base', str(ws / 'log'), 'build',
        '--base-paths', str(ws / 'src'), '--packages-select', PACKAGE,
        '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install'),
    ]
    result = subprocess.run(
        command, cwd=ws, env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout}\n{result.stderr}'
    return ws


@pytest.fixture(scope='module')
def prefix(workspace):
    """Return the package's install prefix, install/cylinder_hydro."""
    return workspace / 'install' / PACKAGE


@pytest.fixture(scope='module')
def installed_env(prefix):
    """Return an environment that runs the installed package rather than the source tree."""
    site_packages = list(prefix.glob('lib/python*/site-packages'))
    assert len(site_packages) == 1, f'expected one site-packages under {prefix}'
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(site_packages[0])] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
    )
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        [str(prefix), sys.prefix]
        + [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    )
    return env


def test_setup_declares_console_scripts():
    assert CONSOLE_SCRIPTS, 'setup.py declares no console_scripts'
    assert len(set(CONSOLE_SCRIPTS)) == len(CONSOLE_SCRIPTS)


@pytest.mark.parametrize('executable', CONSOLE_SCRIPTS)
def test_executable_installed_for_ros2_run(prefix, executable):
    # `ros2 run cylinder_hydro X` looks in lib/cylinder_hydro, not bin/.
    path = prefix / 'lib' / PACKAGE / executable
    assert path.is_file(), f'{path} is missing'
    assert os.access(path, os.X_OK), f'{path} is not executable'


def test_ament_index_marker_installed(prefix):
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file()


def test_package_xml_installed(prefix):
    installed = prefix / 'share' / PACKAGE / 'package.xml'
    assert installed.read_bytes() == (REPO / 'package.xml').read_bytes()


def test_config_files_installed(prefix):
    sources = sorted((REPO / 'config').glob('*.yaml'))
    assert sources, 'config/ holds no parameter files'
    for source in sources:
        installed = prefix / 'share' / PACKAGE / 'config' / source.name
        assert installed.is_file(), f'{installed} is missing'
        assert installed.read_bytes() == source.read_bytes()


def test_installed_package_shadows_the_source_tree(workspace, prefix, installed_env):
    # Otherwise the --help runs below could pass on the editable install alone.
    result = subprocess.run(
        [sys.executable, '-c', f'import {PACKAGE}; print({PACKAGE}.__file__)'],
        cwd=workspace, env=installed_env, capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert Path(result.stdout.strip()).resolve().is_relative_to(prefix.resolve())


@pytest.mark.parametrize('executable', CONSOLE_SCRIPTS)
def test_executable_prints_help(workspace, prefix, installed_env, ros_domain_id, executable):
    result = subprocess.run(
        [str(prefix / 'lib' / PACKAGE / executable), '--help'],
        cwd=workspace, env=installed_env, capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, f'{executable} --help failed:\n{result.stderr}'
    assert 'usage' in result.stdout.lower(), result.stdout


def test_dev_environment_finds_share_files():
    # pip's editable install leaves data_files out; ./dev links them into .venv/share.
    if Path(sys.prefix).resolve() != (REPO / '.venv').resolve():
        pytest.skip('checks the .venv that ./dev sets up')
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(PACKAGE))
    assert (share / 'package.xml').read_bytes() == (REPO / 'package.xml').read_bytes()
    sources = sorted((REPO / 'config').glob('*.yaml'))
    assert sources, 'config/ holds no parameter files'
    for source in sources:
        assert (share / 'config' / source.name).read_bytes() == source.read_bytes()


def test_package_xml_declares_dependencies():
    package_module = pytest.importorskip(
        'catkin_pkg.package', reason='catkin_pkg (from colcon-ros) is not installed'
    )
    package = package_module.parse_package(str(REPO / 'package.xml'))
    package.validate()
    assert package.package_format == 3
    assert package.name == PACKAGE
    assert package.version == SETUP['version']
    assert package.licenses == [SETUP['license']]
    assert [e.content for e in package.exports if e.tagname == 'build_type'] == ['ament_python']

    exec_depends = {d.name for d in package.exec_depends}
    assert {'rclpy', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs'} <= exec_depends
    # Each PyPI requirement has a rosdep key: python3-<name>, or python3-<name>-pip when the
    # library exists on PyPI only.
    for requirement in SETUP['install_requires']:
        name = re.split(r'[\s<>=!~;\[]', requirement, maxsplit=1)[0].lower()
        name = {'pyyaml': 'yaml'}.get(name, name)  # rosdep names PyYAML after its module
        keys = {f'python3-{name}', f'python3-{name}-pip'}
        assert keys & exec_depends, f'package.xml has no exec_depend for {requirement}'
    assert {'python3-pytest', 'python3-hypothesis'} <= {d.name for d in package.test_depends}


# A subprocess in which ROS cannot be imported: rclpy, rosidl*, message and interface
# packages are refused by a meta-path finder placed before every other.
_NO_ROS = '''
import importlib, importlib.abc, sys

class NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.partition(".")[0]
        if (top in ("rclpy", "rpyutils") or top.startswith("rosidl")
                or top.endswith(("_msgs", "_interfaces"))):
            raise ImportError(f"blocked: {name}")
        return None

sys.meta_path.insert(0, NoRos())
try:
    importlib.import_module("cylinder_hydro.ros.interface")
except ImportError as error:
    assert "blocked" in str(error), error
else:
    raise SystemExit("the blocker let cylinder_hydro.ros import")
for name in sys.argv[1:]:
    importlib.import_module(name)
assert not [m for m in sys.modules if m.partition(".")[0] == "rclpy"]
print(len(sys.argv) - 1)
'''


def test_numerical_core_imports_without_ros():
    # Every top-level module; ros/ and recording/ (rclpy's serialisation) need ROS.
    modules = sorted(f'{PACKAGE}.{p.stem}' for p in (REPO / PACKAGE).glob('*.py'))
    assert f'{PACKAGE}.parameters' in modules and f'{PACKAGE}.topics' in modules
    result = subprocess.run([sys.executable, '-c', _NO_ROS, *modules], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [str(len(modules))]
