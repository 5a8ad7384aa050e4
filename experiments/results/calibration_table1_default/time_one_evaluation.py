"""Time building the default-mesh calibration model (Ritz basis) and one evaluation; run from the repository root."""
import time
import resource
from uqbrake.calibration.spec import load_calibration_spec, build_model
t0=time.time()
c0=time.process_time()
spec=load_calibration_spec('experiments/calibrate_table1_default.toml')
m=build_model(spec)
t1=time.time()
print(f'build incl. Ritz basis: {t1-t0:.1f} s wall, {time.process_time()-c0:.1f} s CPU, n_dof {m.model.n_dof}, '
      f'Ritz vectors {m._ritz["V"].shape[1]}', flush=True)
p=m()
t2=time.time()
print(f'first evaluation: {t2-t1:.2f} s, {p.freq_hz.size} modes up to {p.freq_hz.max():.0f} Hz', flush=True)
p=m({'rotor_stiffness_scale':1.02})
t3=time.time()
print(f'second evaluation (new theta): {t3-t2:.2f} s', flush=True)
S=m.frequency_sensitivities({'rotor_stiffness_scale':1.02}, ['rotor_stiffness_scale','rotor_density_scale','E_z'])
t4=time.time()
print(f'sensitivities (3): {t4-t3:.2f} s')
print('peak RSS MB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024)
