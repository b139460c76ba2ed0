"""Published reference data used by the validation cases and tests."""
import numpy as np

# Martin, J. C. & Moyce, W. J. (1952) An experimental study of the collapse of
# liquid columns on a rigid horizontal plane. Phil. Trans. R. Soc. Lond. A 244,
# 312-324, Figure 3, n^2 = 2 (column height 2a), a = 2.25 in: surge-front
# position Z = z/a against T = t sqrt(2 g / a), points read off the figure.
MARTIN_MOYCE_T = np.array([0.832, 1.219, 1.997, 2.547, 3.345, 4.034])
MARTIN_MOYCE_Z = np.array([1.217, 1.474, 2.292, 2.995, 4.134, 4.944])

# Koshizuka, S. & Oka, Y. (1996) Moving-particle semi-implicit method for
# fragmentation of incompressible fluid. Nucl. Sci. Eng. 123, 421-434:
# their experiment, same non-dimensional variables, L = a.
KOSHIZUKA_OKA_T = np.array([0.381, 0.769, 1.153, 1.537, 1.935, 2.323, 2.719, 3.096])
KOSHIZUKA_OKA_Z = np.array([1.111, 1.252, 1.505, 1.892, 2.241, 2.615, 3.003, 3.624])


def surge_front(time_s, x_front_m, a_m, g=9.81, data="martin_moyce"):
    """Relative error of a simulated surge front at the reference times.

    Returns (T, Z_ref, Z_sim, relative error) for the reference points inside
    the simulated time range.
    """
    T_ref, Z_ref = ((MARTIN_MOYCE_T, MARTIN_MOYCE_Z) if data == "martin_moyce"
                    else (KOSHIZUKA_OKA_T, KOSHIZUKA_OKA_Z))
    T = np.asarray(time_s) * np.sqrt(2 * g / a_m)
    Z = np.asarray(x_front_m) / a_m
    keep = (T_ref >= T.min()) & (T_ref <= T.max())
    Zs = np.interp(T_ref[keep], T, Z)
    return T_ref[keep], Z_ref[keep], Zs, (Zs - Z_ref[keep]) / Z_ref[keep]
