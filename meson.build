project(
  'frictionlab',
  version: files('frictionlab/VERSION'),    # the one source of the version (docs/install.md)
  license: 'BSD-3-Clause',
  license_files: ['LICENSE'],
  meson_version: '>= 1.1.0',
  default_options: ['buildtype=release', 'b_ndebug=if-release', 'c_std=c99'],
)

# -Dpure=true: the pure-Python package on the Python twins, a py3-none-any wheel that needs
# no compiler (docs/install.md); otherwise the Cython kernels are compiled.
compiled = not get_option('pure')
py = import('python').find_installation(pure: not compiled)
package_dir = py.get_install_dir() / 'frictionlab'

if compiled
  add_languages('c', 'cython', native: false)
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
endif

subdir('frictionlab')

# The course, as package data for `frictionlab course DIR` (frictionlab/course.py): the
# student copies of the notebooks and labs, made here (tools/student_copy.py: the solution
# cells and hidden tests removed, outputs cleared), so that no answer key is installed; and
# the docs they cite. The instructor versions stay in the repository (docs/grading.md).
course_dir = package_dir / 'course_files'
student_copy = files('tools/student_copy.py')
student_copy_code = files('frictionlab/grading/notebooks.py')    # what makes a student copy
foreach folder : ['notebooks', 'labs']
  notebooks = run_command(py, student_copy, '--list', folder, check: true).stdout().split()
  foreach notebook : notebooks
    custom_target(
      folder + '-' + notebook,
      input: folder / notebook,
      output: notebook,
      command: [py, student_copy, '@INPUT@', '@OUTPUT@'],
      depend_files: student_copy_code,
      install: true,
      install_dir: course_dir / folder,
      install_tag: 'python-runtime',
    )
  endforeach
endforeach
# the docs the course cites (not the book's sources, nor the developers' pages:
# tools/student_copy.py, DOCS_LEFT_OUT)
course_docs = run_command(py, student_copy, '--list-docs', check: true).stdout().split()
install_data(course_docs, install_dir: course_dir, preserve_path: true,
             install_tag: 'python-runtime')
