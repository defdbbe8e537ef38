# Pure-Python modules and the .pxd reference cards are installed as a tree, so a
# new module needs no edit here; the Cython sources are compiled below.
install_subdir(
  '.',
  install_dir: py.get_install_dir() / 'frictionlab',
  exclude_files: ['meson.build', '_kernels/_engine.pyx', '_kernels/_batch.pyx'],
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

# The batch kernel (docs/batch.md) vectorises across simulations: the widest x86-64 level the
# build machine runs (a build for other machines sets FRICTIONLAB_BATCH_ISA=generic or a
# -march level), and the C library's vector exp where it links. Still no -ffast-math:
# -fno-math-errno (exp need not set errno) and -fno-trapping-math (no FP trap is enabled) only
# let the vectoriser work; -ffp-contract=off keeps a*b+c rounded twice, as the scalar kernel.
batch_isa = run_command(py, '-c',
  'import os; print(os.environ.get("FRICTIONLAB_BATCH_ISA", "auto"))', check: true
).stdout().strip()
batch_args = cc.get_supported_arguments('-fno-math-errno', '-fno-trapping-math',
                                        '-ffp-contract=off')
isa_name = 'generic'
lanes = '2'
if batch_isa == 'auto' and host_machine.cpu_family() == 'x86_64'
  foreach level : [['x86-64-v4', 'avx512f', '8'], ['x86-64-v3', 'avx2', '4']]
    if isa_name == 'generic' and cc.has_argument('-march=' + level[0])
      probe = cc.run('int main(void) { __builtin_cpu_init(); return !__builtin_cpu_supports("'
                     + level[1] + '"); }', name: 'build machine runs ' + level[0])
      if probe.returncode() == 0
        isa_name = level[0]
        lanes = level[2]
      endif
    endif
  endforeach
elif batch_isa not in ['auto', 'generic']
  isa_name = batch_isa
endif
if isa_name != 'generic'
  batch_args += ['-march=' + isa_name]
endif
vector_exp = cc.links('''
#include <math.h>
extern double exp(double) __attribute__((simd("notinbranch")));
double x[64], y[64];
int main(void) { for (int i = 0; i < 64; i++) y[i] = exp(x[i]); return (int) y[3]; }
''', args: batch_args + ['-O3', '-lm'], name: 'libmvec vector exp')
batch_args += ['-DFL_VECTOR_EXP=' + (vector_exp ? '1' : '0'),
               '-DFL_SIMD_ISA="' + isa_name + '"', '-DFL_LANES=' + lanes]

py.extension_module(
  '_batch', '_kernels/_batch.pyx',
  cython_args: cython_args,
  c_args: c_args + batch_args,
  dependencies: [m_dep],
  install: true,
  subdir: 'frictionlab/_kernels',
)
