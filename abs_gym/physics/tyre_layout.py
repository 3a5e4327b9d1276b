"""Packed layout of :class:`abs_gym.params.tyre.TyreParams` for the numba Magic Formula kernels.

``TyreParams.pack()`` returns a contiguous float64 vector ``p`` of length :data:`N_PACKED`:
slot ``I_<NAME>`` holds the `.tir` coefficient ``<NAME>`` in SI units (the reader converts
``[UNITS]``), with the documented neutral value when the file does not give it (see
:mod:`abs_gym.params.tir`). After the :data:`COEFFICIENTS` come four slots that are not file
entries: the format flag (:data:`I_FORMAT`, so that the kernels branch between the PAC2002 / MF 5.2
and the MF 6.1 equations), whether the file has PTX/PTY relaxation coefficients, and two derived
constants (Fz0' = FNOMIN LFZO and the pressure increment dpi).

This module is the single definition of the layout: kernels index ``p`` only through these
constants (numba treats module-level integers as compile-time constants).
"""

from __future__ import annotations

COEFFICIENTS: tuple[str, ...] = (
    # Dimensions, vertical, operating conditions (dimensional, converted to SI by the reader)
    "FNOMIN",
    "UNLOADED_RADIUS",
    "WIDTH",
    "ASPECT_RATIO",
    "RIM_RADIUS",
    "RIM_WIDTH",
    "VERTICAL_STIFFNESS",
    "VERTICAL_DAMPING",
    "BREFF",
    "DREFF",
    "FREFF",
    "LONGVL",
    "VXLOW",
    "LONGITUDINAL_STIFFNESS",
    "LATERAL_STIFFNESS",
    "INFLPRES",
    "NOMPRES",
    "PFZ1",
    "MBELT",
    "QTZ1",
    # Validity ranges (absent: no limit)
    "KPUMIN",
    "KPUMAX",
    "ALPMIN",
    "ALPMAX",
    "CAMMIN",
    "CAMMAX",
    "FZMIN",
    "FZMAX",
    "PRESMIN",
    "PRESMAX",
    # Scaling factors (neutral 1)
    "LFZO",
    "LCX",
    "LMUX",
    "LEX",
    "LKX",
    "LHX",
    "LVX",
    "LGAX",
    "LCY",
    "LMUY",
    "LEY",
    "LKY",
    "LHY",
    "LVY",
    "LGAY",
    "LTR",
    "LRES",
    "LGAZ",
    "LXAL",
    "LYKA",
    "LVYKA",
    "LS",
    "LSGKP",
    "LSGAL",
    "LGYR",
    "LMX",
    "LVMX",
    "LMY",
    "LMP",
    "LKYC",
    "LKZC",
    "LMUV",
    # Longitudinal
    "PCX1",
    "PDX1",
    "PDX2",
    "PDX3",
    "PEX1",
    "PEX2",
    "PEX3",
    "PEX4",
    "PKX1",
    "PKX2",
    "PKX3",
    "PHX1",
    "PHX2",
    "PVX1",
    "PVX2",
    "PPX1",
    "PPX2",
    "PPX3",
    "PPX4",
    "RBX1",
    "RBX2",
    "RBX3",
    "RCX1",
    "REX1",
    "REX2",
    "RHX1",
    "PTX1",
    "PTX2",
    "PTX3",
    # Overturning and rolling resistance (read, not used by the kernels)
    "QSX1",
    "QSX2",
    "QSX3",
    "QSY1",
    "QSY2",
    "QSY3",
    "QSY4",
    # Lateral
    "PCY1",
    "PDY1",
    "PDY2",
    "PDY3",
    "PEY1",
    "PEY2",
    "PEY3",
    "PEY4",
    "PEY5",
    "PKY1",
    "PKY2",
    "PKY3",
    "PKY4",
    "PKY5",
    "PKY6",
    "PKY7",
    "PHY1",
    "PHY2",
    "PHY3",
    "PVY1",
    "PVY2",
    "PVY3",
    "PVY4",
    "PPY1",
    "PPY2",
    "PPY3",
    "PPY4",
    "PPY5",
    "RBY1",
    "RBY2",
    "RBY3",
    "RBY4",
    "RCY1",
    "REY1",
    "REY2",
    "RHY1",
    "RHY2",
    "RVY1",
    "RVY2",
    "RVY3",
    "RVY4",
    "RVY5",
    "RVY6",
    "PTY1",
    "PTY2",
    # Aligning
    "QBZ1",
    "QBZ2",
    "QBZ3",
    "QBZ4",
    "QBZ5",
    "QBZ6",
    "QBZ9",
    "QBZ10",
    "QCZ1",
    "QDZ1",
    "QDZ2",
    "QDZ3",
    "QDZ4",
    "QDZ6",
    "QDZ7",
    "QDZ8",
    "QDZ9",
    "QDZ10",
    "QDZ11",
    "QEZ1",
    "QEZ2",
    "QEZ3",
    "QEZ4",
    "QEZ5",
    "QHZ1",
    "QHZ2",
    "QHZ3",
    "QHZ4",
    "SSZ1",
    "SSZ2",
    "SSZ3",
    "SSZ4",
    "PPZ1",
    "PPZ2",
    # MF 6.1 carcass stiffness: load and pressure dependence of LONGITUDINAL_STIFFNESS,
    # LATERAL_STIFFNESS (Besselink, Schmeitz & Pacejka 2010, eqs 17-18; neutral 0)
    "PCFX1",
    "PCFX2",
    "PCFX3",
    "PCFY1",
    "PCFY2",
    "PCFY3",
)

"""Coefficient names in packed order (upper-case, as in `.tir` files)."""

# Dimensions, vertical, operating conditions (dimensional, converted to SI by the reader)
I_FNOMIN = 0
I_UNLOADED_RADIUS = 1
I_WIDTH = 2
I_ASPECT_RATIO = 3
I_RIM_RADIUS = 4
I_RIM_WIDTH = 5
I_VERTICAL_STIFFNESS = 6
I_VERTICAL_DAMPING = 7
I_BREFF = 8
I_DREFF = 9
I_FREFF = 10
I_LONGVL = 11
I_VXLOW = 12
I_LONGITUDINAL_STIFFNESS = 13
I_LATERAL_STIFFNESS = 14
I_INFLPRES = 15
I_NOMPRES = 16
I_PFZ1 = 17
I_MBELT = 18
I_QTZ1 = 19
# Validity ranges (absent: no limit)
I_KPUMIN = 20
I_KPUMAX = 21
I_ALPMIN = 22
I_ALPMAX = 23
I_CAMMIN = 24
I_CAMMAX = 25
I_FZMIN = 26
I_FZMAX = 27
I_PRESMIN = 28
I_PRESMAX = 29
# Scaling factors (neutral 1)
I_LFZO = 30
I_LCX = 31
I_LMUX = 32
I_LEX = 33
I_LKX = 34
I_LHX = 35
I_LVX = 36
I_LGAX = 37
I_LCY = 38
I_LMUY = 39
I_LEY = 40
I_LKY = 41
I_LHY = 42
I_LVY = 43
I_LGAY = 44
I_LTR = 45
I_LRES = 46
I_LGAZ = 47
I_LXAL = 48
I_LYKA = 49
I_LVYKA = 50
I_LS = 51
I_LSGKP = 52
I_LSGAL = 53
I_LGYR = 54
I_LMX = 55
I_LVMX = 56
I_LMY = 57
I_LMP = 58
I_LKYC = 59
I_LKZC = 60
I_LMUV = 61
# Longitudinal
I_PCX1 = 62
I_PDX1 = 63
I_PDX2 = 64
I_PDX3 = 65
I_PEX1 = 66
I_PEX2 = 67
I_PEX3 = 68
I_PEX4 = 69
I_PKX1 = 70
I_PKX2 = 71
I_PKX3 = 72
I_PHX1 = 73
I_PHX2 = 74
I_PVX1 = 75
I_PVX2 = 76
I_PPX1 = 77
I_PPX2 = 78
I_PPX3 = 79
I_PPX4 = 80
I_RBX1 = 81
I_RBX2 = 82
I_RBX3 = 83
I_RCX1 = 84
I_REX1 = 85
I_REX2 = 86
I_RHX1 = 87
I_PTX1 = 88
I_PTX2 = 89
I_PTX3 = 90
# Overturning and rolling resistance (read, not used by the kernels)
I_QSX1 = 91
I_QSX2 = 92
I_QSX3 = 93
I_QSY1 = 94
I_QSY2 = 95
I_QSY3 = 96
I_QSY4 = 97
# Lateral
I_PCY1 = 98
I_PDY1 = 99
I_PDY2 = 100
I_PDY3 = 101
I_PEY1 = 102
I_PEY2 = 103
I_PEY3 = 104
I_PEY4 = 105
I_PEY5 = 106
I_PKY1 = 107
I_PKY2 = 108
I_PKY3 = 109
I_PKY4 = 110
I_PKY5 = 111
I_PKY6 = 112
I_PKY7 = 113
I_PHY1 = 114
I_PHY2 = 115
I_PHY3 = 116
I_PVY1 = 117
I_PVY2 = 118
I_PVY3 = 119
I_PVY4 = 120
I_PPY1 = 121
I_PPY2 = 122
I_PPY3 = 123
I_PPY4 = 124
I_PPY5 = 125
I_RBY1 = 126
I_RBY2 = 127
I_RBY3 = 128
I_RBY4 = 129
I_RCY1 = 130
I_REY1 = 131
I_REY2 = 132
I_RHY1 = 133
I_RHY2 = 134
I_RVY1 = 135
I_RVY2 = 136
I_RVY3 = 137
I_RVY4 = 138
I_RVY5 = 139
I_RVY6 = 140
I_PTY1 = 141
I_PTY2 = 142
# Aligning
I_QBZ1 = 143
I_QBZ2 = 144
I_QBZ3 = 145
I_QBZ4 = 146
I_QBZ5 = 147
I_QBZ6 = 148
I_QBZ9 = 149
I_QBZ10 = 150
I_QCZ1 = 151
I_QDZ1 = 152
I_QDZ2 = 153
I_QDZ3 = 154
I_QDZ4 = 155
I_QDZ6 = 156
I_QDZ7 = 157
I_QDZ8 = 158
I_QDZ9 = 159
I_QDZ10 = 160
I_QDZ11 = 161
I_QEZ1 = 162
I_QEZ2 = 163
I_QEZ3 = 164
I_QEZ4 = 165
I_QEZ5 = 166
I_QHZ1 = 167
I_QHZ2 = 168
I_QHZ3 = 169
I_QHZ4 = 170
I_SSZ1 = 171
I_SSZ2 = 172
I_SSZ3 = 173
I_SSZ4 = 174
I_PPZ1 = 175
I_PPZ2 = 176
# MF 6.1 carcass stiffness: load and pressure dependence
I_PCFX1 = 177
I_PCFX2 = 178
I_PCFX3 = 179
I_PCFY1 = 180
I_PCFY2 = 181
I_PCFY3 = 182

# Flag and derived slots (set by TyreParams.pack(), not read from the file)
I_FORMAT = 183  # format flag: 0.0 = PAC2002 / MF 5.2 equations, 1.0 = MF 6.1 equations
I_HAS_PT = 184  # 1.0 if the file gives PTX1 and PTY1, PTY2 (eqs 9-10 used), else 0.0 (eqs 15, 18)
I_FZ0P = 185  # derived: Fz0' = FNOMIN * LFZO [N]
I_DPI = 186  # derived: dpi = (INFLPRES - NOMPRES) / NOMPRES (0 when NOMPRES is 0)
# How the kernels' surface multipliers mu_x, mu_y (which multiply LMUX, LMUY) act beyond the peak
# factor, set by abs_gym.params.surface.packed_for_scaling (the friction scaling of the run):
I_SURF_KEXP = 187  # the slip stiffnesses Kxk, Kya are multiplied by mu^I_SURF_KEXP (0: "peak")
I_SURF_SIGMA = 188  # 1.0: the relaxation lengths scale with the slip stiffness ("curve"), else kept

N_COEFFICIENTS = 183
N_PACKED = 189

FORMAT_CODES: dict[str, float] = {"PAC2002": 0.0, "MF52": 0.0, "MF61": 1.0}
"""Value of the FORMAT slot for each `TyreParams.format`."""
