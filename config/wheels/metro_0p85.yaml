# Monobloc metro wheel of Chiello et al. (2006), Part 3, Section 4.1:
# diameter 0.85 m, mass 332 kg, straight web 0.022 m thick; axial modes 0L0-0L7.
#
# natural_frequency_hz: Table 3.
# damping (structural damping factor eta, fraction): 1 % for n = 0, 1 (axle damping),
#   0.01 % otherwise (Section 4.1).
# phi_y (mass-normalised lateral amplitude at the contact point, kg^-1/2): derived from
#   Table 3 through eq. (15), phi_y^2 = eta_c * omega / (|gamma| N), using the column
#   printed with the most significant digits, |gamma| N max = 0.5 s/m * 62.5 kN = 31 250 N s/m:
#     0L0: sqrt(0.0780 * 2 pi 326  / 31250) = 0.071502
#     0L1: sqrt(0.2296 * 2 pi 239  / 31250) = 0.10504
#     0L2: sqrt(0.1324 * 2 pi 447  / 31250) = 0.10908
#     0L3: sqrt(0.0528 * 2 pi 1154 / 31250) = 0.11068
#     0L4: sqrt(0.0298 * 2 pi 2058 / 31250) = 0.11104
#     0L5: sqrt(0.0198 * 2 pi 3066 / 31250) = 0.11048
#     0L6: sqrt(0.0144 * 2 pi 4130 / 31250) = 0.10935
#     0L7: sqrt(0.0110 * 2 pi 5222 / 31250) = 0.10747
#   The other two columns (|gamma| N min = 0.05 * 25 kN, reference = 0.1 * 45 kN) are
#   reproduced from these amplitudes to their printed rounding (test/test_wheel_file.py).
# phi_z: unknown for this wheel (the paper gives no vertical amplitudes), so 0:
#   vertical dynamics (k_zz, k_yz, lateral offset) are INACTIVE with this wheel.
#   Bring finite-element modes with phi_z (tabulated against the lateral offset) to use them.
name: metro_0p85
description: Monobloc metro wheel, 0.85 m, axial modes 0L0-0L7 (Chiello et al. 2006, Table 3)
modes:
  - {name: 0L0, natural_frequency_hz: 326.0,  damping: 1.0e-2, phi_y: 0.071502, phi_z: 0.0}
  - {name: 0L1, natural_frequency_hz: 239.0,  damping: 1.0e-2, phi_y: 0.10504,  phi_z: 0.0}
  - {name: 0L2, natural_frequency_hz: 447.0,  damping: 1.0e-4, phi_y: 0.10908,  phi_z: 0.0}
  - {name: 0L3, natural_frequency_hz: 1154.0, damping: 1.0e-4, phi_y: 0.11068,  phi_z: 0.0}
  - {name: 0L4, natural_frequency_hz: 2058.0, damping: 1.0e-4, phi_y: 0.11104,  phi_z: 0.0}
  - {name: 0L5, natural_frequency_hz: 3066.0, damping: 1.0e-4, phi_y: 0.11048,  phi_z: 0.0}
  - {name: 0L6, natural_frequency_hz: 4130.0, damping: 1.0e-4, phi_y: 0.10935,  phi_z: 0.0}
  - {name: 0L7, natural_frequency_hz: 5222.0, damping: 1.0e-4, phi_y: 0.10747,  phi_z: 0.0}
