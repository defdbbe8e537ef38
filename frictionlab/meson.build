# Pure-Python modules and the .pxd reference cards are installed as a tree, so a
# new module needs no edit here; the Cython sources are compiled below. The course is not
# part of this tree: the top-level meson.build installs its student copy.
# _kernels/pure.py marks the pure-Python install (frictionlab/_backend.py): only that build
# installs it.
# Byte code left in the source tree (an editable install, a run from the checkout) is never
# installed: every folder's __pycache__ is excluded, listed when the build is configured.
pycache_dirs = run_command(
  py, '-c',
  'import pathlib, sys; root = pathlib.Path(sys.argv[1]); ' +
  'print("\\n".join(sorted((p.relative_to(root) / "__pycache__").as_posix() ' +
  'for p in [root, *root.rglob("*")] if p.is_dir() and p.name != "__pycache__")))',
  meson.current_source_dir(),
  check: true,
).stdout().strip().split('\n')

install_subdir(
  '.',
  install_dir: package_dir,
  exclude_files: ['meson.build', '_kernels/_engine.pyx', '_kernels/_batch.pyx']
                 + (compiled ? ['_kernels/pure.py'] : []),
  exclude_directories: pycache_dirs,
)

if not compiled
  subdir_done()
endif

# Every module outside the batch kernel's dispatched builds is compiled for the baseline of
# its architecture: on x86-64 an explicit -march=x86-64 after any CFLAGS, so that a
# -march=native there cannot leak into code that runs before the CPU is asked what it has.
baseline_args = []
if host_machine.cpu_family() == 'x86_64'
  baseline_args = cc.get_supported_arguments('-march=x86-64', '-mtune=generic')
endif

# The batch kernel (docs/batch.md; docs/install.md, "CPU dispatch") vectorises across
# simulations. It is compiled once per x86-64 level -- the baseline, v3 (AVX2, FMA) and v4
# (AVX-512) -- as _batch_generic, _batch_x86_64_v3 and _batch_x86_64_v4 from the one
# _batch.pyx, and frictionlab._kernels.levels imports the widest one the running CPU
# supports (asked through _engine.cpu_levels, itself compiled for the baseline). A level is
# built only where the compiler takes its -march and can ask the CPU for it
# (__builtin_cpu_supports with level names: GCC >= 12, Clang >= 16); elsewhere (aarch64,
# MSVC) the generic build alone. Still no -ffast-math: -fno-math-errno (exp need not set
# errno) and -fno-trapping-math (no FP trap is enabled) only let the vectoriser work;
# -ffp-contract=off keeps a*b+c rounded twice at every level (no FMA contraction), as the
# scalar kernel.
level_probe = '''int main(void) { __builtin_cpu_init();
  return __builtin_cpu_supports("x86-64-v3") + __builtin_cpu_supports("x86-64-v4"); }'''
can_dispatch = (host_machine.cpu_family() == 'x86_64'
                and cc.compiles(level_probe, name: 'CPU level query (__builtin_cpu_supports)'))

py.extension_module(
  '_engine', '_kernels/_engine.pyx',
  cython_args: cython_args,
  c_args: c_args + baseline_args + ['-DFL_CPU_LEVELS=' + (can_dispatch ? '1' : '0')],
  dependencies: [m_dep],
  install: true,
  subdir: 'frictionlab/_kernels',
)

batch_common = cc.get_supported_arguments('-fno-math-errno', '-fno-trapping-math',
                                          '-ffp-contract=off')
# [level, its -march arguments, doubles per vector register]
batch_levels = [['generic', baseline_args, '2']]
if can_dispatch
  foreach level : [['x86-64-v3', '4'], ['x86-64-v4', '8']]
    if cc.has_argument('-march=' + level[0])
      batch_levels += [[level[0], ['-march=' + level[0]], level[1]]]
    endif
  endforeach
endif
vector_exp_probe = '''
#include <math.h>
extern double exp(double) __attribute__((simd("notinbranch")));
double x[64], y[64];
int main(void) { for (int i = 0; i < 64; i++) y[i] = exp(x[i]); return (int) y[3]; }
'''
foreach level : batch_levels
  isa_args = batch_common + level[1]
  vector_exp = cc.links(vector_exp_probe, args: isa_args + ['-O3', '-lm'],
                        name: 'libmvec vector exp at ' + level[0])
  module = '_batch_' + level[0].underscorify()
  py.extension_module(
    module, '_kernels/_batch.pyx',
    cython_args: cython_args + ['--module-name', 'frictionlab._kernels.' + module],
    c_args: c_args + isa_args + ['-DFL_VECTOR_EXP=' + (vector_exp ? '1' : '0'),
                                 '-DFL_SIMD_ISA="' + level[0] + '"', '-DFL_LANES=' + level[2]],
    dependencies: [m_dep],
    install: true,
    subdir: 'frictionlab/_kernels',
  )
endforeach
