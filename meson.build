project(
  'frictionlab', 'c', 'cython',
  version: '0.1.0',
  license: 'BSD-3-Clause',
  meson_version: '>= 1.1.0',
  default_options: ['buildtype=release', 'b_ndebug=if-release', 'c_std=c99'],
)

py = import('python').find_installation(pure: false)
cc = meson.get_compiler('c')
m_dep = cc.find_library('m', required: false)

# Cython directives, declared once for every kernel.
cython_args = [
  '-X', 'language_level=3',
  '-X', 'boundscheck=False',
  '-X', 'wraparound=False',
  '-X', 'cdivision=True',
  '-X', 'initializedcheck=False',
  '-X', 'embedsignature=True',
]
# -O3 and strict IEEE semantics: no -ffast-math, so kernel and Python twin agree bit for bit.
c_args = cc.get_supported_arguments('-O3', '-Wno-unused-function', '-Wno-unreachable-code')

subdir('frictionlab')

# The course, as package data for `frictionlab course DIR` (frictionlab/course.py): the
# notebooks, labs and the docs they cite, whole folders, so a file added there needs no edit here.
foreach folder : ['notebooks', 'labs', 'docs']
  install_subdir(
    folder,
    install_dir: py.get_install_dir() / 'frictionlab' / 'course_files',
    exclude_directories: ['.ipynb_checkpoints'],
  )
endforeach
