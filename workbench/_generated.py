"""Numeric model generated from workbench.symbolic by workbench.codegen.

DO NOT EDIT: regenerate with ``python -m workbench.codegen``.

Parameter vector p (ServoParams.vector()): R, kappa, T, Ps, Pe, mu, C, x_max, L0, d_s, gap, area_k, q1, q2, q3, q4, p_flow_test, A, Va0, Vb0, stroke, mass, Fdf, beta, Fsfmax, Dv, Fc, Fs, vs, sigma2, sigma0, sigma1, F_stop, spool_wn, spool_zeta, n_poly, h_wall, line_length, line_diameter.

State x (a tuple of NX floats): y, v, Pa, Pb.
"""
import math

import numpy as np

from workbench._jit import jit


@jit(inline='always')
def pow_diff(b, e):
    """b**(2 e) - b**(1 + e) with one power: q (q - b), q = b**e."""
    q = b ** e
    return q * (q - b)

SIDES = ('forward', 'reverse')
MODES = ('slip', 'band', 'stick')
N_CONSTS = 24
#: Length of ServoParams.vector(), and of the parameters-alone values a Plant appends
#: to it (derived).
N_PARAMS = 39
N_DERIVED = 18

#: The model options this module implements, and their short name.
OPTIONS = {'spool': False, 'heat': 'adiabatic', 'lines': False, 'centre': 'paper', 'friction': 'zeroband'}
MODEL_TAG = 'base'
#: The friction law (workbench.model.friction.get_law(FRICTION): its guards, checks, ...).
FRICTION = 'zeroband'
#: The friction-mode codes its guards assign, and the index of its state (-1: none).
FRICTION_MODES = ('stick', 'band', 'slip', 'endstop')
FRICTION_STATE = -1

#: The state vector: names, units, length.
STATE_NAMES = ('y', 'v', 'Pa', 'Pb')
STATE_UNITS = ('m', 'm/s', 'Pa', 'Pa')
NX = 4
#: The index of each state in x (X_<NAME> for the state named <name>).
X_Y = 0
X_V = 1
X_PA = 2
X_PB = 3
#: Whether a state (not the held command) sets the valve side, and which.
SIDE_FROM_STATE = False
SIDE_STATE = -1

#: Index of each parameter in p.
I_R = 0
I_kappa = 1
I_T = 2
I_Ps = 3
I_Pe = 4
I_mu = 5
I_C = 6
I_x_max = 7
I_L0 = 8
I_d_s = 9
I_gap = 10
I_area_k = 11
I_q1 = 12
I_q2 = 13
I_q3 = 14
I_q4 = 15
I_p_flow_test = 16
I_A = 17
I_Va0 = 18
I_Vb0 = 19
I_stroke = 20
I_mass = 21
I_Fdf = 22
I_beta = 23
I_Fsfmax = 24
I_Dv = 25
I_Fc = 26
I_Fs = 27
I_vs = 28
I_sigma2 = 29
I_sigma0 = 30
I_sigma1 = 31
I_F_stop = 32
I_spool_wn = 33
I_spool_zeta = 34
I_n_poly = 35
I_h_wall = 36
I_line_length = 37
I_line_diameter = 38

#: Friction-mode codes (workbench.symbolic.motion.MODE_CODES).
STICK = 0
BAND = 1
SLIP = 2
ENDSTOP = 3
MODE_NAMES = ('stick', 'band', 'slip', 'endstop')

#: The four flow paths and, per side, which are orifices and which gap leaks.
PATHS = ('supply->A', 'A->exhaust', 'supply->B', 'B->exhaust')
PATH_KINDS = {'forward': ('orifice', 'gap', 'gap', 'orifice'), 'reverse': ('gap', 'orifice', 'orifice', 'gap')}


@jit(inline='always')
def derived_forward(p):
    """The forward side's subexpressions of the parameters alone (what consts_forward reads from
    p[N_PARAMS + 0:]), a tuple."""
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    stroke = p[20]  # stroke
    mass = p[21]  # mass
    t0 = 1/mass
    t5 = 1/(kappa - 1)
    t7 = 1/kappa
    t10 = kappa + 1
    t11 = kappa*t5
    t12 = (2/t10)**t11
    t13 = math.sqrt(t5*pow_diff(2**t11*t10**(-t11), t7))
    t17 = (1/2)*stroke
    t24 = R*T
    return (t0, t5, t7, t10, t11, t12, t13, t17, t24)


@jit(inline='always')
def consts_forward(u, p):
    """Subexpressions of the forward-side f that depend only on the command u [V] and the parameters p;
    computed once per sample (those of the parameters alone read from p when it
    carries them: derived_forward). Returns a tuple of N_CONSTS floats."""
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    stroke = p[20]  # stroke
    mass = p[21]  # mass
    if p.shape[0] > N_PARAMS:
        t0 = p[39]
        t5 = p[40]
        t7 = p[41]
        t10 = p[42]
        t11 = p[43]
        t12 = p[44]
        t13 = p[45]
        t17 = p[46]
        t24 = p[47]
    else:
        t0 = 1/mass
        t5 = 1/(kappa - 1)
        t7 = 1/kappa
        t10 = kappa + 1
        t11 = kappa*t5
        t12 = (2/t10)**t11
        t13 = math.sqrt(t5*pow_diff(2**t11*t10**(-t11), t7))
        t17 = (1/2)*stroke
        t24 = R*T
    t3 = u - 5
    t4 = (1/96)*math.pi*d_s*gap**3/(R*T*mu*(L_0 + (1/5)*t3*x_max))
    t8 = (1/1000)*math.sqrt(2)*C*k_S*math.sqrt(kappa)*(q1*t3 + q2*t3**2 + q3*t3**3 + q4*t3**4)/(P_q*math.sqrt(R))
    t9 = P_s*t8
    t23 = P_e*t8
    return (t0, t3, t4, t5, t7, t8, t9, t10, t11, t12, t13, t17, t23, t24, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@jit(inline='always')
def core_forward_slip(x, s_v, p, c):
    """dx/dt on the forward valve side in the slip friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, s_v (sign of v; unused in stick), p, c = consts_forward(u, p)
    (the per-sample constants of the held command u [V]).
    Returns dx/dt, a tuple in the units of x per second.
    """
    y, v, P_a, P_b = x[0], x[1], x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    F_df = p[22]  # Fdf
    beta = p[23]  # beta
    t0 = c[0]
    t4 = c[2]
    t5 = c[3]
    t7 = c[4]
    t8 = c[5]
    t9 = c[6]
    t12 = c[9]
    t13 = c[10]
    t17 = c[11]
    t23 = c[12]
    t24 = c[13]
    t1 = P_a - P_b
    t2 = A*v
    t6 = P_a/P_s
    t14 = P_s/P_a
    t15 = P_a*t8
    t16 = -P_e*t4*(P_a - P_e) + ((((t9*math.sqrt(t5*pow_diff(t6, t7))) if (t12 <= t6) else (t13*t9))) if (P_a <= P_s) else (-((t15*math.sqrt(t5*pow_diff(t14, t7))) if (t12 <= t14) else (t13*t15))))
    t18 = kappa/(A*(t17 + y) + V_a0)
    t19 = t18*(-P_a*t2 + R*T*t16)
    t20 = P_e/P_b
    t21 = P_b*t8
    t22 = P_b/P_e
    t25 = t24*(P_b*t4*(-P_b + P_s) - ((((t21*math.sqrt(t5*pow_diff(t20, t7))) if (t12 <= t20) else (t13*t21))) if (P_b >= P_e) else (-((t23*math.sqrt(t5*pow_diff(t22, t7))) if (t12 <= t22) else (t13*t23)))))
    t26 = kappa/(A*(t17 - y) + V_b0)
    t27 = t26*(P_b*t2 + t25)
    return (v, t0*(A*t1 - F_df*s_v - beta*v), t19, t27)


@jit(inline='always')
def f_forward_slip(x, u, s_v, p):
    """dx/dt on the forward valve side in the slip friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], s_v (sign of v; unused in stick), p.
    Returns dx/dt, a tuple in the units of x per second.
    """
    return core_forward_slip(x, s_v, p, consts_forward(u, p))


@jit(inline='always')
def core_forward_band(x, s_v, p, c):
    """dx/dt on the forward valve side in the band friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, s_v (sign of Fp; unused in stick), p, c = consts_forward(u, p)
    (the per-sample constants of the held command u [V]).
    Returns dx/dt, a tuple in the units of x per second.
    """
    y, v, P_a, P_b = x[0], x[1], x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    F_sfmax = p[24]  # Fsfmax
    t0 = c[0]
    t4 = c[2]
    t5 = c[3]
    t7 = c[4]
    t8 = c[5]
    t9 = c[6]
    t12 = c[9]
    t13 = c[10]
    t17 = c[11]
    t23 = c[12]
    t24 = c[13]
    t1 = P_a - P_b
    t2 = A*v
    t6 = P_a/P_s
    t14 = P_s/P_a
    t15 = P_a*t8
    t16 = -P_e*t4*(P_a - P_e) + ((((t9*math.sqrt(t5*pow_diff(t6, t7))) if (t12 <= t6) else (t13*t9))) if (P_a <= P_s) else (-((t15*math.sqrt(t5*pow_diff(t14, t7))) if (t12 <= t14) else (t13*t15))))
    t18 = kappa/(A*(t17 + y) + V_a0)
    t19 = t18*(-P_a*t2 + R*T*t16)
    t20 = P_e/P_b
    t21 = P_b*t8
    t22 = P_b/P_e
    t25 = t24*(P_b*t4*(-P_b + P_s) - ((((t21*math.sqrt(t5*pow_diff(t20, t7))) if (t12 <= t20) else (t13*t21))) if (P_b >= P_e) else (-((t23*math.sqrt(t5*pow_diff(t22, t7))) if (t12 <= t22) else (t13*t23)))))
    t26 = kappa/(A*(t17 - y) + V_b0)
    t27 = t26*(P_b*t2 + t25)
    return (v, t0*(A*t1 - F_sfmax*s_v), t19, t27)


@jit(inline='always')
def f_forward_band(x, u, s_v, p):
    """dx/dt on the forward valve side in the band friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], s_v (sign of Fp; unused in stick), p.
    Returns dx/dt, a tuple in the units of x per second.
    """
    return core_forward_band(x, s_v, p, consts_forward(u, p))


@jit(inline='always')
def core_forward_stick(x, s_v, p, c):
    """dx/dt on the forward valve side in the stick friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, s_v (sign of Fp; unused in stick), p, c = consts_forward(u, p)
    (the per-sample constants of the held command u [V]).
    Returns dx/dt, a tuple in the units of x per second.
    """
    y, P_a, P_b = x[0], x[2], x[3]
    kappa = p[1]  # kappa
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    t4 = c[2]
    t5 = c[3]
    t7 = c[4]
    t8 = c[5]
    t9 = c[6]
    t12 = c[9]
    t13 = c[10]
    t17 = c[11]
    t23 = c[12]
    t24 = c[13]
    t6 = P_a/P_s
    t14 = P_s/P_a
    t15 = P_a*t8
    t16 = -P_e*t4*(P_a - P_e) + ((((t9*math.sqrt(t5*pow_diff(t6, t7))) if (t12 <= t6) else (t13*t9))) if (P_a <= P_s) else (-((t15*math.sqrt(t5*pow_diff(t14, t7))) if (t12 <= t14) else (t13*t15))))
    t18 = kappa/(A*(t17 + y) + V_a0)
    t20 = P_e/P_b
    t21 = P_b*t8
    t22 = P_b/P_e
    t25 = t24*(P_b*t4*(-P_b + P_s) - ((((t21*math.sqrt(t5*pow_diff(t20, t7))) if (t12 <= t20) else (t13*t21))) if (P_b >= P_e) else (-((t23*math.sqrt(t5*pow_diff(t22, t7))) if (t12 <= t22) else (t13*t23)))))
    t26 = kappa/(A*(t17 - y) + V_b0)
    return (0, 0, t16*t18*t24, t25*t26)


@jit(inline='always')
def f_forward_stick(x, u, s_v, p):
    """dx/dt on the forward valve side in the stick friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], s_v (sign of Fp; unused in stick), p.
    Returns dx/dt, a tuple in the units of x per second.
    """
    return core_forward_stick(x, s_v, p, consts_forward(u, p))


@jit(inline='always')
def flows_forward(x, u, p):
    """Net mass inflows (dMa, dMb) [kg/s] on the forward side.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], p.
    """
    P_a, P_b = x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    t0 = u - 5
    t1 = (1/96)*math.pi*d_s*gap**3/(R*T*mu*(L_0 + (1/5)*t0*x_max))
    t2 = 1/(kappa - 1)
    t3 = P_a/P_s
    t4 = 1/kappa
    t5 = 2*t4
    t6 = kappa + 1
    t7 = t4*t6
    t8 = (1/1000)*math.sqrt(2)*C*k_S*math.sqrt(kappa)*(q1*t0 + q2*t0**2 + q3*t0**3 + q4*t0**4)/(P_q*math.sqrt(R))
    t9 = P_s*t8
    t10 = kappa*t2
    t11 = (2/t6)**t10
    t12 = 2**t10*t6**(-t10)
    t13 = math.sqrt(t2*(t12**t5 - t12**t7))
    t14 = P_s/P_a
    t15 = P_a*t8
    t16 = P_e/P_b
    t17 = P_b*t8
    t18 = P_b/P_e
    t19 = P_e*t8
    return (-P_e*t1*(P_a - P_e) + ((((t9*math.sqrt(t2*(t3**t5 - t3**t7))) if (t11 <= t3) else (t13*t9))) if (P_a <= P_s) else (-((t15*math.sqrt(t2*(t14**t5 - t14**t7))) if (t11 <= t14) else (t13*t15)))), P_b*t1*(-P_b + P_s) - ((((t17*math.sqrt(t2*(t16**t5 - t16**t7))) if (t11 <= t16) else (t13*t17))) if (P_b >= P_e) else (-((t19*math.sqrt(t2*(t18**t5 - t18**t7))) if (t11 <= t18) else (t13*t19)))))


@jit(inline='always')
def paths_forward(x, u, p):
    """The four path flows [kg/s] on the forward side: supply->A, A->exhaust, supply->B, B->exhaust
    (each signed by its pressure difference). Arguments: x, u, p.
    """
    P_a, P_b = x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    t0 = 1/(kappa - 1)
    t1 = P_a/P_s
    t2 = 1/kappa
    t3 = 2*t2
    t4 = kappa + 1
    t5 = t2*t4
    t6 = u - 5
    t7 = (1/1000)*math.sqrt(2)*C*k_S*math.sqrt(kappa)*(q1*t6 + q2*t6**2 + q3*t6**3 + q4*t6**4)/(P_q*math.sqrt(R))
    t8 = P_s*t7
    t9 = kappa*t0
    t10 = (2/t4)**t9
    t11 = 2**t9*t4**(-t9)
    t12 = math.sqrt(t0*(t11**t3 - t11**t5))
    t13 = P_s/P_a
    t14 = P_a*t7
    t15 = (1/96)*math.pi*d_s*gap**3/(R*T*mu*(L_0 + (1/5)*t6*x_max))
    t16 = P_e/P_b
    t17 = P_b*t7
    t18 = P_b/P_e
    t19 = P_e*t7
    return (((((t8*math.sqrt(t0*(t1**t3 - t1**t5))) if (t1 >= t10) else (t12*t8))) if (P_a <= P_s) else (-((t14*math.sqrt(t0*(t13**t3 - t13**t5))) if (t10 <= t13) else (t12*t14)))), P_e*t15*(P_a - P_e), P_b*t15*(-P_b + P_s), ((((t17*math.sqrt(t0*(t16**t3 - t16**t5))) if (t10 <= t16) else (t12*t17))) if (P_b >= P_e) else (-((t19*math.sqrt(t0*(t18**t3 - t18**t5))) if (t10 <= t18) else (t12*t19)))))


@jit
def jac_forward(x, u, s_v, p):
    """Jacobian [df/dx | df/du] (4 x 5) of the slip-mode f on the forward side.

    Friction enters as its viscous part. Arguments: x, u, s_v, p.
    """
    y, v, P_a, P_b = x[0], x[1], x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    stroke = p[20]  # stroke
    mass = p[21]  # mass
    beta = p[23]  # beta
    t0 = 1/mass
    t1 = A*t0
    t2 = (1/2)*stroke
    t3 = A*(t2 + y) + V_a0
    t4 = A*v
    t5 = P_a - P_e
    t6 = 1/R
    t7 = 1/T
    t8 = gap**3
    t9 = 1/mu
    t10 = math.pi*d_s*t6*t7*t8*t9
    t11 = P_e*t10
    t12 = u - 5
    t13 = L_0 + (1/5)*t12*x_max
    t14 = 1/t13
    t15 = (1/96)*t14
    t16 = t11*t15
    t17 = t12**2
    t18 = t12**3
    t19 = q1*t12 + q2*t17 + q3*t18 + q4*t12**4
    t20 = math.sqrt(2)
    t21 = 1/P_q
    t22 = 1/math.sqrt(R)
    t23 = math.sqrt(kappa)
    t24 = (1/1000)*C*k_S*t20*t21*t22*t23
    t25 = t19*t24
    t26 = 1/(kappa - 1)
    t27 = P_a/P_s
    t28 = 1/kappa
    t29 = 2*t28
    t30 = t27**t29
    t31 = kappa + 1
    t32 = t28*t31
    t33 = t27**t32
    t34 = t30 - t33
    t35 = P_s*math.sqrt(t26*t34)
    t36 = kappa*t26
    t37 = (2/t31)**t36
    t38 = (t27 >= t37)
    t39 = 2**t36*t31**(-t36)
    t40 = math.sqrt(t26*(t39**t29 - t39**t32))
    t41 = t25*t40
    t42 = (P_a <= P_s)
    t43 = 1/P_a
    t44 = P_s*t43
    t45 = t44**t29
    t46 = t44**t32
    t47 = t45 - t46
    t48 = math.sqrt(t26*t47)
    t49 = t25*t48
    t50 = (t44 >= t37)
    t51 = A*kappa
    t52 = kappa/t3
    t53 = t29*t43
    t54 = (1/2000)*C*k_S*t19*t20*t21*t22*t23
    t55 = P_a*t48
    t56 = (1/480)*x_max/t13**2
    t57 = t24*(q1 + q2*(2*u - 10) + 3*q3*t17 + 4*q4*t18)
    t58 = t40*t57
    t59 = R*T
    t60 = A*(t2 - y) + V_b0
    t61 = -P_b + P_s
    t62 = P_b*t10*t15
    t63 = 1/P_b
    t64 = P_e*t63
    t65 = t64**t29
    t66 = t64**t32
    t67 = t65 - t66
    t68 = math.sqrt(t26*t67)
    t69 = t25*t68
    t70 = (t64 >= t37)
    t71 = (P_b >= P_e)
    t72 = P_b/P_e
    t73 = t72**t29
    t74 = t72**t32
    t75 = t73 - t74
    t76 = P_e*math.sqrt(t26*t75)
    t77 = (t72 >= t37)
    t78 = kappa/t60
    t79 = t29*t63
    t80 = P_b*t68
    out = np.empty((4, 5))
    out[0, 0] = 0
    out[0, 1] = 1
    out[0, 2] = 0
    out[0, 3] = 0
    out[0, 4] = 0
    out[1, 0] = 0
    out[1, 1] = -beta*t0
    out[1, 2] = t1
    out[1, 3] = -t1
    out[1, 4] = 0
    out[2, 0] = -t51*(-P_a*t4 + R*T*(-t16*t5 + ((((t25*t35) if t38 else (P_s*t41))) if t42 else (-((P_a*t49) if t50 else (P_a*t41))))))/t3**2
    out[2, 1] = -A*P_a*t52
    out[2, 2] = t52*(R*T*(-t16 + ((((t35*t54*(t30*t53 - t32*t33*t43)/t34) if t38 else (0))) if t42 else (-((t49 + t54*t55*(t28*t31*t43*t46 - t45*t53)/t47) if t50 else (t41))))) - t4)
    out[2, 3] = 0
    out[2, 4] = t52*t59*(t11*t5*t56 + ((((t35*t57) if t38 else (P_s*t58))) if t42 else (-((t55*t57) if t50 else (P_a*t58)))))
    out[3, 0] = t51*(P_b*t4 + t59*(t61*t62 - ((((P_b*t69) if t70 else (P_b*t41))) if t71 else (-((t25*t76) if t77 else (P_e*t41))))))/t60**2
    out[3, 1] = A*P_b*t78
    out[3, 2] = 0
    out[3, 3] = t78*(t4 + t59*((1/96)*math.pi*d_s*t14*t6*t61*t7*t8*t9 - t62 - ((((t54*t80*(t28*t31*t63*t66 - t65*t79)/t67 + t69) if t70 else (t41))) if t71 else (-((t54*t76*(-t32*t63*t74 + t73*t79)/t75) if t77 else (0))))))
    out[3, 4] = t59*t78*(-P_b*t10*t56*t61 - ((((t57*t80) if t70 else (P_b*t58))) if t71 else (-((t57*t76) if t77 else (P_e*t58)))))
    return out


@jit(inline='always')
def derived_reverse(p):
    """The reverse side's subexpressions of the parameters alone (what consts_reverse reads from
    p[N_PARAMS + 9:]), a tuple."""
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    stroke = p[20]  # stroke
    mass = p[21]  # mass
    t0 = 1/mass
    t5 = 1/(kappa - 1)
    t7 = 1/kappa
    t10 = kappa + 1
    t11 = kappa*t5
    t12 = (2/t10)**t11
    t13 = math.sqrt(t5*pow_diff(2**t11*t10**(-t11), t7))
    t17 = (1/2)*stroke
    t24 = R*T
    return (t0, t5, t7, t10, t11, t12, t13, t17, t24)


@jit(inline='always')
def consts_reverse(u, p):
    """Subexpressions of the reverse-side f that depend only on the command u [V] and the parameters p;
    computed once per sample (those of the parameters alone read from p when it
    carries them: derived_reverse). Returns a tuple of N_CONSTS floats."""
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    stroke = p[20]  # stroke
    mass = p[21]  # mass
    if p.shape[0] > N_PARAMS:
        t0 = p[48]
        t5 = p[49]
        t7 = p[50]
        t10 = p[51]
        t11 = p[52]
        t12 = p[53]
        t13 = p[54]
        t17 = p[55]
        t24 = p[56]
    else:
        t0 = 1/mass
        t5 = 1/(kappa - 1)
        t7 = 1/kappa
        t10 = kappa + 1
        t11 = kappa*t5
        t12 = (2/t10)**t11
        t13 = math.sqrt(t5*pow_diff(2**t11*t10**(-t11), t7))
        t17 = (1/2)*stroke
        t24 = R*T
    t3 = 5 - u
    t4 = (1/96)*math.pi*d_s*gap**3/(R*T*mu*(L_0 + (1/5)*t3*x_max))
    t8 = (1/1000)*math.sqrt(2)*C*k_S*math.sqrt(kappa)*(q1*t3 + q2*t3**2 + q3*t3**3 + q4*t3**4)/(P_q*math.sqrt(R))
    t15 = P_e*t8
    t21 = P_s*t8
    return (t0, t3, t4, t5, t7, t8, t10, t11, t12, t13, t15, t17, t21, t24, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@jit(inline='always')
def core_reverse_slip(x, s_v, p, c):
    """dx/dt on the reverse valve side in the slip friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, s_v (sign of v; unused in stick), p, c = consts_reverse(u, p)
    (the per-sample constants of the held command u [V]).
    Returns dx/dt, a tuple in the units of x per second.
    """
    y, v, P_a, P_b = x[0], x[1], x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    F_df = p[22]  # Fdf
    beta = p[23]  # beta
    t0 = c[0]
    t4 = c[2]
    t5 = c[3]
    t7 = c[4]
    t8 = c[5]
    t12 = c[8]
    t13 = c[9]
    t15 = c[10]
    t17 = c[11]
    t21 = c[12]
    t24 = c[13]
    t1 = P_a - P_b
    t2 = A*v
    t6 = P_e/P_a
    t9 = P_a*t8
    t14 = P_a/P_e
    t16 = P_a*t4*(-P_a + P_s) - ((((t9*math.sqrt(t5*pow_diff(t6, t7))) if (t12 <= t6) else (t13*t9))) if (P_a >= P_e) else (-((t15*math.sqrt(t5*pow_diff(t14, t7))) if (t12 <= t14) else (t13*t15))))
    t18 = kappa/(A*(t17 + y) + V_a0)
    t19 = t18*(-P_a*t2 + R*T*t16)
    t20 = P_b/P_s
    t22 = P_s/P_b
    t23 = P_b*t8
    t25 = t24*(-P_e*t4*(P_b - P_e) + ((((t21*math.sqrt(t5*pow_diff(t20, t7))) if (t12 <= t20) else (t13*t21))) if (P_b <= P_s) else (-((t23*math.sqrt(t5*pow_diff(t22, t7))) if (t12 <= t22) else (t13*t23)))))
    t26 = kappa/(A*(t17 - y) + V_b0)
    t27 = t26*(P_b*t2 + t25)
    return (v, t0*(A*t1 - F_df*s_v - beta*v), t19, t27)


@jit(inline='always')
def f_reverse_slip(x, u, s_v, p):
    """dx/dt on the reverse valve side in the slip friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], s_v (sign of v; unused in stick), p.
    Returns dx/dt, a tuple in the units of x per second.
    """
    return core_reverse_slip(x, s_v, p, consts_reverse(u, p))


@jit(inline='always')
def core_reverse_band(x, s_v, p, c):
    """dx/dt on the reverse valve side in the band friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, s_v (sign of Fp; unused in stick), p, c = consts_reverse(u, p)
    (the per-sample constants of the held command u [V]).
    Returns dx/dt, a tuple in the units of x per second.
    """
    y, v, P_a, P_b = x[0], x[1], x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    F_sfmax = p[24]  # Fsfmax
    t0 = c[0]
    t4 = c[2]
    t5 = c[3]
    t7 = c[4]
    t8 = c[5]
    t12 = c[8]
    t13 = c[9]
    t15 = c[10]
    t17 = c[11]
    t21 = c[12]
    t24 = c[13]
    t1 = P_a - P_b
    t2 = A*v
    t6 = P_e/P_a
    t9 = P_a*t8
    t14 = P_a/P_e
    t16 = P_a*t4*(-P_a + P_s) - ((((t9*math.sqrt(t5*pow_diff(t6, t7))) if (t12 <= t6) else (t13*t9))) if (P_a >= P_e) else (-((t15*math.sqrt(t5*pow_diff(t14, t7))) if (t12 <= t14) else (t13*t15))))
    t18 = kappa/(A*(t17 + y) + V_a0)
    t19 = t18*(-P_a*t2 + R*T*t16)
    t20 = P_b/P_s
    t22 = P_s/P_b
    t23 = P_b*t8
    t25 = t24*(-P_e*t4*(P_b - P_e) + ((((t21*math.sqrt(t5*pow_diff(t20, t7))) if (t12 <= t20) else (t13*t21))) if (P_b <= P_s) else (-((t23*math.sqrt(t5*pow_diff(t22, t7))) if (t12 <= t22) else (t13*t23)))))
    t26 = kappa/(A*(t17 - y) + V_b0)
    t27 = t26*(P_b*t2 + t25)
    return (v, t0*(A*t1 - F_sfmax*s_v), t19, t27)


@jit(inline='always')
def f_reverse_band(x, u, s_v, p):
    """dx/dt on the reverse valve side in the band friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], s_v (sign of Fp; unused in stick), p.
    Returns dx/dt, a tuple in the units of x per second.
    """
    return core_reverse_band(x, s_v, p, consts_reverse(u, p))


@jit(inline='always')
def core_reverse_stick(x, s_v, p, c):
    """dx/dt on the reverse valve side in the stick friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, s_v (sign of Fp; unused in stick), p, c = consts_reverse(u, p)
    (the per-sample constants of the held command u [V]).
    Returns dx/dt, a tuple in the units of x per second.
    """
    y, P_a, P_b = x[0], x[2], x[3]
    kappa = p[1]  # kappa
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    t4 = c[2]
    t5 = c[3]
    t7 = c[4]
    t8 = c[5]
    t12 = c[8]
    t13 = c[9]
    t15 = c[10]
    t17 = c[11]
    t21 = c[12]
    t24 = c[13]
    t6 = P_e/P_a
    t9 = P_a*t8
    t14 = P_a/P_e
    t16 = P_a*t4*(-P_a + P_s) - ((((t9*math.sqrt(t5*pow_diff(t6, t7))) if (t12 <= t6) else (t13*t9))) if (P_a >= P_e) else (-((t15*math.sqrt(t5*pow_diff(t14, t7))) if (t12 <= t14) else (t13*t15))))
    t18 = kappa/(A*(t17 + y) + V_a0)
    t20 = P_b/P_s
    t22 = P_s/P_b
    t23 = P_b*t8
    t25 = t24*(-P_e*t4*(P_b - P_e) + ((((t21*math.sqrt(t5*pow_diff(t20, t7))) if (t12 <= t20) else (t13*t21))) if (P_b <= P_s) else (-((t23*math.sqrt(t5*pow_diff(t22, t7))) if (t12 <= t22) else (t13*t23)))))
    t26 = kappa/(A*(t17 - y) + V_b0)
    return (0, 0, t16*t18*t24, t25*t26)


@jit(inline='always')
def f_reverse_stick(x, u, s_v, p):
    """dx/dt on the reverse valve side in the stick friction mode.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], s_v (sign of Fp; unused in stick), p.
    Returns dx/dt, a tuple in the units of x per second.
    """
    return core_reverse_stick(x, s_v, p, consts_reverse(u, p))


@jit(inline='always')
def flows_reverse(x, u, p):
    """Net mass inflows (dMa, dMb) [kg/s] on the reverse side.

    Arguments: x = (y [m], v [m/s], Pa [Pa], Pb [Pa]) a tuple, u [V], p.
    """
    P_a, P_b = x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    t0 = 5 - u
    t1 = (1/96)*math.pi*d_s*gap**3/(R*T*mu*(L_0 + (1/5)*t0*x_max))
    t2 = 1/(kappa - 1)
    t3 = P_e/P_a
    t4 = 1/kappa
    t5 = 2*t4
    t6 = kappa + 1
    t7 = t4*t6
    t8 = (1/1000)*math.sqrt(2)*C*k_S*math.sqrt(kappa)*(q1*t0 + q2*t0**2 + q3*t0**3 + q4*t0**4)/(P_q*math.sqrt(R))
    t9 = P_a*t8
    t10 = kappa*t2
    t11 = (2/t6)**t10
    t12 = 2**t10*t6**(-t10)
    t13 = math.sqrt(t2*(t12**t5 - t12**t7))
    t14 = P_a/P_e
    t15 = P_e*t8
    t16 = P_b/P_s
    t17 = P_s*t8
    t18 = P_s/P_b
    t19 = P_b*t8
    return (P_a*t1*(-P_a + P_s) - ((((t9*math.sqrt(t2*(t3**t5 - t3**t7))) if (t11 <= t3) else (t13*t9))) if (P_a >= P_e) else (-((t15*math.sqrt(t2*(t14**t5 - t14**t7))) if (t11 <= t14) else (t13*t15)))), -P_e*t1*(P_b - P_e) + ((((t17*math.sqrt(t2*(t16**t5 - t16**t7))) if (t11 <= t16) else (t13*t17))) if (P_b <= P_s) else (-((t19*math.sqrt(t2*(t18**t5 - t18**t7))) if (t11 <= t18) else (t13*t19)))))


@jit(inline='always')
def paths_reverse(x, u, p):
    """The four path flows [kg/s] on the reverse side: supply->A, A->exhaust, supply->B, B->exhaust
    (each signed by its pressure difference). Arguments: x, u, p.
    """
    P_a, P_b = x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    t0 = 5 - u
    t1 = (1/96)*math.pi*d_s*gap**3/(R*T*mu*(L_0 + (1/5)*t0*x_max))
    t2 = 1/(kappa - 1)
    t3 = P_e/P_a
    t4 = 1/kappa
    t5 = 2*t4
    t6 = kappa + 1
    t7 = t4*t6
    t8 = (1/1000)*math.sqrt(2)*C*k_S*math.sqrt(kappa)*(q1*t0 + q2*t0**2 + q3*t0**3 + q4*t0**4)/(P_q*math.sqrt(R))
    t9 = P_a*t8
    t10 = kappa*t2
    t11 = (2/t6)**t10
    t12 = 2**t10*t6**(-t10)
    t13 = math.sqrt(t2*(t12**t5 - t12**t7))
    t14 = P_a/P_e
    t15 = P_e*t8
    t16 = P_b/P_s
    t17 = P_s*t8
    t18 = P_s/P_b
    t19 = P_b*t8
    return (P_a*t1*(-P_a + P_s), ((((t9*math.sqrt(t2*(t3**t5 - t3**t7))) if (t11 <= t3) else (t13*t9))) if (P_a >= P_e) else (-((t15*math.sqrt(t2*(t14**t5 - t14**t7))) if (t11 <= t14) else (t13*t15)))), ((((t17*math.sqrt(t2*(t16**t5 - t16**t7))) if (t11 <= t16) else (t13*t17))) if (P_b <= P_s) else (-((t19*math.sqrt(t2*(t18**t5 - t18**t7))) if (t11 <= t18) else (t13*t19)))), P_e*t1*(P_b - P_e))


@jit
def jac_reverse(x, u, s_v, p):
    """Jacobian [df/dx | df/du] (4 x 5) of the slip-mode f on the reverse side.

    Friction enters as its viscous part. Arguments: x, u, s_v, p.
    """
    y, v, P_a, P_b = x[0], x[1], x[2], x[3]
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    P_s = p[3]  # Ps
    P_e = p[4]  # Pe
    mu = p[5]  # mu
    C = p[6]  # C
    x_max = p[7]  # x_max
    L_0 = p[8]  # L0
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    stroke = p[20]  # stroke
    mass = p[21]  # mass
    beta = p[23]  # beta
    t0 = 1/mass
    t1 = A*t0
    t2 = (1/2)*stroke
    t3 = A*(t2 + y) + V_a0
    t4 = A*v
    t5 = -P_a + P_s
    t6 = 1/R
    t7 = 1/T
    t8 = gap**3
    t9 = 1/mu
    t10 = math.pi*d_s*t6*t7*t8*t9
    t11 = P_a*t10
    t12 = 5 - u
    t13 = L_0 + (1/5)*t12*x_max
    t14 = 1/t13
    t15 = (1/96)*t14
    t16 = t11*t15
    t17 = 1/(kappa - 1)
    t18 = 1/P_a
    t19 = P_e*t18
    t20 = 1/kappa
    t21 = 2*t20
    t22 = t19**t21
    t23 = kappa + 1
    t24 = t20*t23
    t25 = t19**t24
    t26 = t22 - t25
    t27 = math.sqrt(t17*t26)
    t28 = t12**2
    t29 = t12**3
    t30 = q1*t12 + q2*t28 + q3*t29 + q4*t12**4
    t31 = math.sqrt(2)
    t32 = 1/P_q
    t33 = 1/math.sqrt(R)
    t34 = math.sqrt(kappa)
    t35 = (1/1000)*C*k_S*t31*t32*t33*t34
    t36 = t30*t35
    t37 = t27*t36
    t38 = kappa*t17
    t39 = (2/t23)**t38
    t40 = (t19 >= t39)
    t41 = 2**t38*t23**(-t38)
    t42 = math.sqrt(t17*(t41**t21 - t41**t24))
    t43 = t36*t42
    t44 = (P_a >= P_e)
    t45 = P_a/P_e
    t46 = t45**t21
    t47 = t45**t24
    t48 = t46 - t47
    t49 = P_e*math.sqrt(t17*t48)
    t50 = (t45 >= t39)
    t51 = A*kappa
    t52 = kappa/t3
    t53 = t18*t21
    t54 = P_a*t27
    t55 = (1/2000)*C*k_S*t30*t31*t32*t33*t34
    t56 = (1/480)*x_max/t13**2
    t57 = t35*(-q1 + q2*(2*u - 10) - 3*q3*t28 - 4*q4*t29)
    t58 = t42*t57
    t59 = R*T
    t60 = A*(t2 - y) + V_b0
    t61 = P_b - P_e
    t62 = P_e*t10*t15
    t63 = P_b/P_s
    t64 = t63**t21
    t65 = t63**t24
    t66 = t64 - t65
    t67 = P_s*math.sqrt(t17*t66)
    t68 = (t63 >= t39)
    t69 = (P_b <= P_s)
    t70 = 1/P_b
    t71 = P_s*t70
    t72 = t71**t21
    t73 = t71**t24
    t74 = t72 - t73
    t75 = math.sqrt(t17*t74)
    t76 = t36*t75
    t77 = (t71 >= t39)
    t78 = kappa/t60
    t79 = t21*t70
    t80 = P_b*t75
    out = np.empty((4, 5))
    out[0, 0] = 0
    out[0, 1] = 1
    out[0, 2] = 0
    out[0, 3] = 0
    out[0, 4] = 0
    out[1, 0] = 0
    out[1, 1] = -beta*t0
    out[1, 2] = t1
    out[1, 3] = -t1
    out[1, 4] = 0
    out[2, 0] = -t51*(-P_a*t4 + R*T*(t16*t5 - ((((P_a*t37) if t40 else (P_a*t43))) if t44 else (-((t36*t49) if t50 else (P_e*t43))))))/t3**2
    out[2, 1] = -A*P_a*t52
    out[2, 2] = t52*(R*T*((1/96)*math.pi*d_s*t14*t5*t6*t7*t8*t9 - t16 - ((((t37 + t54*t55*(t18*t20*t23*t25 - t22*t53)/t26) if t40 else (t43))) if t44 else (-((t49*t55*(-t18*t24*t47 + t46*t53)/t48) if t50 else (0))))) - t4)
    out[2, 3] = 0
    out[2, 4] = t52*t59*(t11*t5*t56 - ((((t54*t57) if t40 else (P_a*t58))) if t44 else (-((t49*t57) if t50 else (P_e*t58)))))
    out[3, 0] = t51*(P_b*t4 + t59*(-t61*t62 + ((((t36*t67) if t68 else (P_s*t43))) if t69 else (-((P_b*t76) if t77 else (P_b*t43))))))/t60**2
    out[3, 1] = A*P_b*t78
    out[3, 2] = 0
    out[3, 3] = t78*(t4 + t59*(-t62 + ((((t55*t67*(-t24*t65*t70 + t64*t79)/t66) if t68 else (0))) if t69 else (-((t55*t80*(t20*t23*t70*t73 - t72*t79)/t74 + t76) if t77 else (t43))))))
    out[3, 4] = t59*t78*(-P_e*t10*t56*t61 + ((((t57*t67) if t68 else (P_s*t58))) if t69 else (-((t57*t80) if t77 else (P_b*t58)))))
    return out


@jit
def derived(p):
    """The values consts_<side> reads from a parameter vector that carries them: p = [ServoParams.vector(), derived(vector)]
    (what workbench.Plant builds). An array of N_DERIVED floats."""
    out = np.empty(18)
    d = derived_forward(p)
    out[0] = d[0]
    out[1] = d[1]
    out[2] = d[2]
    out[3] = d[3]
    out[4] = d[4]
    out[5] = d[5]
    out[6] = d[6]
    out[7] = d[7]
    out[8] = d[8]
    d = derived_reverse(p)
    out[9] = d[0]
    out[10] = d[1]
    out[11] = d[2]
    out[12] = d[3]
    out[13] = d[4]
    out[14] = d[5]
    out[15] = d[6]
    out[16] = d[7]
    out[17] = d[8]
    return out


@jit(inline='always')
def side_of(x, u):
    """Valve side of the held command u [V]: 0 forward (u >= 5 V), 1 reverse."""
    return 0 if u >= 5.0 else 1


@jit(inline='always')
def side_g(x, side):
    """The side is the held command's: it cannot change within a sample."""
    return -1.0


@jit(inline='always')
def rest_state(y0, P, u, p):
    """The state at rest: position y0 [m], v = 0, both chambers at P [Pa], the added
    states at rest under the held command u [V]."""
    return (y0, 0.0, P, P)


@jit(inline='always')
def consts(u, side, p):
    """Per-sample constants of side 0 (forward) or 1 (reverse) at command u [V]."""
    if side == 0:
        return consts_forward(u, p)
    return consts_reverse(u, p)


@jit
def rhs(x, side, mode, s_v, p, c):
    """dx/dt (a tuple) on valve side 0/1 in friction mode `mode` (an end stop moves like stick)."""
    if side == 0:
        if mode == SLIP:
            return core_forward_slip(x, s_v, p, c)
        elif mode == BAND:
            return core_forward_band(x, s_v, p, c)
        return core_forward_stick(x, s_v, p, c)
    if mode == SLIP:
        return core_reverse_slip(x, s_v, p, c)
    elif mode == BAND:
        return core_reverse_band(x, s_v, p, c)
    return core_reverse_stick(x, s_v, p, c)


@jit(inline='always')
def axpy(x, a, k):
    """x + a k, elementwise."""
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3])


@jit(inline='always')
def rk4_sum(x, h6, k1, k2, k3, k4):
    """x + h6 (k1 + 2 k2 + 2 k3 + k4), elementwise (the RK4 update, h6 = h / 6)."""
    return (x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]), x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]), x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]), x[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]))


@jit(inline='always')
def set_yv(x, y, v):
    """x with position y [m] and velocity v [m/s] replaced (the mode resets)."""
    return (y, v, x[2], x[3])


@jit(inline='always')
def as_state(a):
    """The state tuple of a float array of length NX."""
    return (a[0], a[1], a[2], a[3])


@jit(inline='always')
def valve_area(a, p):
    """Effective area S [m^2] at opening a = |u - 5| [V] (Eq. 4).
    """
    T = p[2]  # T
    k_S = p[11]  # area_k
    q1 = p[12]  # q1
    q2 = p[13]  # q2
    q3 = p[14]  # q3
    q4 = p[15]  # q4
    P_q = p[16]  # p_flow_test
    return ((1/1000)*math.sqrt(T)*k_S*(a**4*q4 + a**3*q3 + a**2*q2 + a*q1)/P_q,)


@jit(inline='always')
def orifice_flow(P1, P2, S, p):
    """Orifice mass flow [kg/s] from P1 [Pa] to P2 [Pa] through S [m^2] (Eqs. 5-6); negative if P2 > P1.
    """
    R = p[0]  # R
    kappa = p[1]  # kappa
    T = p[2]  # T
    C = p[6]  # C
    t0 = 1/(kappa - 1)
    t1 = P2/P1
    t2 = 1/kappa
    t3 = 2*t2
    t4 = kappa + 1
    t5 = t2*t4
    t6 = math.sqrt(2)*C*S*math.sqrt(kappa)/(math.sqrt(R)*math.sqrt(T))
    t7 = P1*t6
    t8 = kappa*t0
    t9 = (2/t4)**t8
    t10 = 2**t8*t4**(-t8)
    t11 = math.sqrt(t0*(t10**t3 - t10**t5))
    t12 = P1/P2
    t13 = P2*t6
    return (((((t7*math.sqrt(t0*(t1**t3 - t1**t5))) if (t1 >= t9) else (t11*t7))) if (P1 >= P2) else (-((t13*math.sqrt(t0*(t12**t3 - t12**t5))) if (t12 >= t9) else (t11*t13)))),)


@jit(inline='always')
def gap_flow(P1, P2, rho, L, p):
    """Gap mass flow [kg/s] from P1 to P2 [Pa], density rho [kg/m^3], overlap L [m] (Eq. 14).
    """
    mu = p[5]  # mu
    d_s = p[9]  # d_s
    gap = p[10]  # gap
    return ((1/96)*math.pi*d_s*gap**3*rho*(P1 - P2)/(L*mu),)


@jit(inline='always')
def pressure_force(P_a, P_b, p):
    """Pressure force Fp = A (Pa - Pb) [N].
    """
    A = p[17]  # A
    return (A*(P_a - P_b),)


@jit(inline='always')
def volumes(y, p):
    """Chamber volumes (Va, Vb) [m^3] at position y [m] (Eq. 36).
    """
    A = p[17]  # A
    V_a0 = p[18]  # Va0
    V_b0 = p[19]  # Vb0
    stroke = p[20]  # stroke
    t0 = (1/2)*stroke
    return (A*(t0 + y) + V_a0, A*(t0 - y) + V_b0)
