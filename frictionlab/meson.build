# Pure-Python modules and the .pxd reference cards are installed as a tree, so a
# new module needs no edit here; the Cython sources are compiled below.
install_subdir(
  '.',
  install_dir: py.get_install_dir() / 'frictionlab',
  exclude_files: ['meson.build', '_kernels/_engine.pyx'],
  exclude_directories: ['__pycache__', '_kernels/__pycache__'],
)

py.extension_module(
  '_engine', '_kernels/_engine.pyx',
  cython_args: cython_args,
  c_args: c_args,
  dependencies: [m_dep],
  install: true,
  subdir: 'frictionlab/_kernels',
)
