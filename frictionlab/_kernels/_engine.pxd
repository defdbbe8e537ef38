# What the compiled engine shares with the batch kernel (frictionlab/_kernels/_batch.pyx):
# the checked builders of the model and controller structs from the plain tuples and dicts
# the Python side makes (frictionlab/_backend.py, the controllers' kernel_config()). Each
# checks every value before it reaches C and raises ValueError naming what is wrong.
from frictionlab._kernels.lugre cimport LuGre
from frictionlab._kernels.plant cimport Plant, Signal, Reference
from frictionlab._kernels.io cimport Sensor, Actuator
from frictionlab._kernels.control cimport SMC, PID

cdef LuGre lugre_from(p, str what=*) except *
cdef Plant plant_from(plant) except *
cdef Sensor sensor_from(sensor, double T) except *
cdef Actuator actuator_from(actuator) except *
cdef Reference reference_from(reference) except *
cdef object fill_signal(Signal* s, spec, str what)
cdef SMC smc_from(J, k1, alpha, K_sw, phi, u_max, T, observer, rfnn, bound) except *
cdef PID pid_from(kp, ki, kd, u_max, T, observer) except *
