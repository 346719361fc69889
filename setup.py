"""ament_python / setuptools build of contact_state_estimator."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'contact_state_estimator'


def config_files():
    """(install dir, files) for everything under config/, keeping subfolders."""
    entries = {}
    for path in glob('config/**/*', recursive=True):
        if os.path.isfile(path):
            target = os.path.join('share', PACKAGE, os.path.dirname(path))
            entries.setdefault(target, []).append(path)
    return sorted(entries.items())


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
        *config_files(),
    ],
    install_requires=['setuptools', 'numpy', 'shapely>=2,<3', 'PyYAML'],
    zip_safe=True,
    maintainer='contact_state_estimator maintainers',
    maintainer_email='maintainers@contact-state-estimator.invalid',
    description='Contact situations compatible with measured planar reaction wrenches.',
    license='Apache-2.0',
    tests_require=['pytest'],
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'contact_state_estimator = contact_state_estimator.ros.entry:main',
            'contact_state_classify = contact_state_estimator.tools.classify:main',
            'contact_state_demo = contact_state_estimator.tools.demo:main',
            'contact_state_replay = contact_state_estimator.tools.replay:main',
            'contact_state_explicit = contact_state_estimator.tools.explicit:main',
            'contact_state_plot = contact_state_estimator.tools.plot:main',
            'contact_state_tune = contact_state_estimator.tools.tune:main',
            'contact_state_ctl = contact_state_estimator.tools.ctl:main',
            'contact_state_situations = contact_state_estimator.tools.situations:main',
        ],
    },
)
