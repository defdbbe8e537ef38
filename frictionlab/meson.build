py.install_sources(
  '__init__.py', '__main__.py', 'params.py', 'friction.py', 'signals.py', 'plant.py',
  'observers.py', 'controllers.py', 'simulate.py', 'results.py', 'plotting.py',
  '_backend.py', '_config.py',
  subdir: 'frictionlab',
)
py.install_sources(
  '_kernels/__init__.py', '_kernels/lugre.pxd', '_kernels/plant.pxd', '_kernels/io.pxd',
  '_kernels/observer.pxd',
  subdir: 'frictionlab/_kernels',
)
py.extension_module(
  '_engine', '_kernels/_engine.pyx',
  cython_args: cython_args,
  c_args: c_args,
  dependencies: [m_dep],
  install: true,
  subdir: 'frictionlab/_kernels',
)
