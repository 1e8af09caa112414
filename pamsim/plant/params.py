"""Every physical parameter of the MuJoCo plant, with where its value comes from."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .. import paper_data
from ..errors import ConfigError
from ..fielddocs import documented_fields
from ..hardware import ADC_BITS, ADC_RANGE_V, POT_SUPPLY_V, POT_TRAVEL_DEG
from ..pressure import P_MAX_MPA
from ..units import INCH

__all__ = ["PlantParams", "MAX_TRANSPORT_DELAY_S", "MAX_LSB_DEG", "MAX_ELEMENTS"]

#: Most Maxwell-slip elements per muscle (PAMSIM_MAX_ELEMENTS of mjcf/plugin/pam.h).
MAX_ELEMENTS = 8

#: Longest transport delay a parameter file may set [s]: chosen, ten times the rig's
#: whole dead time (110 ms, Table 2's d = 22 at 5 ms).
MAX_TRANSPORT_DELAY_S = 1.0
#: Coarsest angle resolution of the ADC a parameter file may set [deg]: chosen, a tenth
#: of the smallest RMSTE the paper reports (Table 4, about 1 deg).
MAX_LSB_DEG = 0.1


@documented_fields
@dataclass(frozen=True)
class PlantParams:
    """Every physical parameter of the plant, with where its value comes from.

    Vary them with :func:`dataclasses.replace`; "fitted" values were produced by
    ``pamsim plant fit`` (docs/plant.md).
    """

    # -- geometry (Section 2, Table 1, Figure 1) --------------------------------------
    #: Pulley radius R [m]: chosen (Figure 1a shows R, the paper gives no value). With
    #: the muscles' margins to slack it sets only the torque scale (stiffness, inertia,
    #: damping and friction grow as R^2 when the fit follows); 3 cm keeps the fitted k
    #: within the 1.1-1.3 the literature uses (docs/plant.md, sensitivity).
    pulley_radius_m: float = 0.03
    #: Deflated muscle length y0 [m] (Table 1: 22 in).
    deflated_length_m: float = paper_data.TABLE1["y0_in"] * INCH
    #: Nominal muscle length y_N at theta = 0 [m] (Table 1: 15 in).
    nominal_length_m: float = paper_data.TABLE1["yN_in"] * INCH
    #: Rest (braid) diameter [m] (Section 2.1: "1.0 inches of diameter").
    muscle_diameter_m: float = 1.0 * INCH
    #: Cable between anchor and muscle at theta = 0 [m]: chosen (rig.xml).
    cable_length_m: float = 0.1
    # -- force law (Tondu and Lopez 2000) ----------------------------------------------
    #: Initial braid angle alpha0 [deg]: 20 deg (a = 22.6, b = 8.55, ideal maximum
    #: contraction 38.6 %), the lower end of the literature's 20-25 deg: the one that
    #: leaves room for Table 1's 31.8 % nominal contraction with k in 1.1-1.3.
    braid_angle_deg: float = 20.0
    #: Tondu-Lopez k at high pressure, k_inf [-]: 1, the ideal braid, which the muscle
    #: approaches as the pressure outweighs the inner tube's elasticity (Tondu, J. Intell.
    #: Mater. Syst. Struct. 23, 2012); chosen.
    tondu_k: float = 1.0
    #: Rise of k towards low pressure, k(P) = k_inf + k_rise exp(-P / P_k) [-]: fitted
    #: (pamsim plant fit). k(0.2 MPa) = 1.21, k(0.9 MPa) = 1.12, inside the 1.1-1.3 that
    #: Tondu and Lopez (IEEE Control Systems 20(2), 2000) and later users report; the
    #: free contraction then grows from 32.0 % at 0.2 MPa (Table 1's 31.8 % is 1.9 deg
    #: short of slack) to 34.3 % at 0.9 MPa. 0 is the constant-k law.
    tondu_k_rise: float = 0.23656
    #: Pressure scale P_k of the fall of k [MPa]: fitted (pamsim plant fit).
    tondu_k_pressure_mpa: float = 1.4089
    # -- valve (SMC ITV2030-212S) and tube --------------------------------------------
    #: Filling time constant [s]: ITV-class regulators settle within about 0.1 s; kept
    #: at 10 ms so the dead time lives in the transport delay (docs/plant.md).
    valve_tau_fill_s: float = 0.010
    #: Exhausting time constant [s]: 1.5x the filling one (literature: 1.5-2x).
    valve_tau_exhaust_s: float = 0.015
    #: Transport delay of valve electronics and tube [s]: fitted (pamsim plant fit: d = 22
    #: on the multisine, every experiment's d and their mean).
    transport_delay_s: float = 0.098
    #: Upper end of the valve's output range [MPa] (ITV2030-212S: 0.9 MPa).
    p_max_mpa: float = P_MAX_MPA
    # -- hysteresis (Maxwell-slip, Vo-Minh 2011) ---------------------------------------
    #: Total slip force as a share of the pressure force on the cross-section, h A0 P
    #: [-]: fitted (pamsim plant fit). Near the free contraction the muscle's own force
    #: is only a few times h A0 P, so its force loops are 10-30 % wide there (the 5-15 %
    #: reported for braided McKibbens is for the working range); docs/plant.md.
    hysteresis_frac: float = 0.018798
    #: Multiplier on hysteresis_frac for sweeps (0 switches hysteresis off) [-].
    hysteresis_scale: float = 1.0
    #: Share of the slip force per element [-]: chosen, three elements as in Capace 2019.
    hysteresis_weights: tuple[float, ...] = (0.5, 0.3, 0.2)
    #: Pre-slip travel per element [m]: chosen, 3-30 mm against a stroke of R theta =
    #: +-10 mm at +-20 deg, so loops round off over the sines' and steps' amplitudes
    #: (shorter ones stiffen the multisine and make stick-slip, docs/plant.md).
    hysteresis_preslip_m: tuple[float, ...] = (3.0e-3, 10.0e-3, 30.0e-3)
    # -- joint, return spring, link ----------------------------------------------------
    #: Stiffness of the pressure-independent return spring [N m/rad]: fitted (pamsim
    #: plant fit) with its share of the joint's stiffness at P0 = 0.2 MPa held below
    #: 0.3 (what the empty muscles' bladders, the cables and the leg dummy keep).
    return_stiffness_nm_per_rad: float = 2.5484
    #: Saturation angle theta_s of the return spring's saturating part,
    #: S = K (s theta + (1 - s) theta_s tanh(theta / theta_s)) [deg]: chosen, half the
    #: joint's range; it acts only with return_linear_share below 1 (kept for sweeps).
    return_saturation_deg: float = 30.0
    #: Share s of the return spring that stays linear [-] (see return_saturation_deg):
    #: 1, a linear spring (the reach comes from the muscles); 0 is a purely saturating
    #: spring.
    return_linear_share: float = 1.0
    #: Viscous damping at the joint (bearing, leg dummy) [N m s/rad]: fitted (pamsim
    #: plant fit).
    joint_damping_nms_per_rad: float = 1.3367
    #: Viscous damping of each muscle per MPa of its pressure, B = b P [N s/m/MPa]: fitted
    #: (pamsim plant fit). It acts through the muscle's tension, so a slack muscle has
    #: none, and it follows the pressures as the muscle's stiffness does; 0.3-1.3 N s/mm
    #: over 0.2-0.9 MPa, below the 1.6-2.9 N s/mm of the three-element models (Reynolds
    #: et al., Ann. Biomed. Eng. 31, 2003).
    muscle_damping_ns_per_m_mpa: float = 1528.0
    #: Coulomb friction at the joint [N m] (MuJoCo joint ``frictionloss``): 0, off. Sharp
    #: Coulomb friction makes the multisine's identified model depend on stick-slip, not
    #: on the dynamics (docs/plant.md); kept as a MuJoCo-native lever for sweeps.
    joint_frictionloss_nm: float = 0.0
    #: Regularised Coulomb friction of the braid and joint, ``F tanh(omega / omega_s)``
    #: [N m]: McKibben friction is nearly velocity independent at speed (Klute,
    #: Czerniecki and Hannaford, IEEE/ASME AIM 1999), the tanh regularisation is the
    #: standard smooth Coulomb model (Andersson, Soderberg and Bjorklund, Tribology
    #: International 40, 2007); fitted (pamsim plant fit). 0 switches it off.
    tanh_friction_nm: float = 0.30777
    #: Its velocity scale omega_s [rad/s]: viscous ``F / omega_s`` below, Coulomb ``F``
    #: above: chosen (40 deg/s, between the multisine's and the tracking sines' speeds).
    tanh_friction_rate_rad_s: float = 0.7
    #: Link mass (bar with a leg dummy) [kg]: fitted (pamsim plant fit; it sets the torque
    #: per inertia that Table 2's b1 + b2 measure).
    link_mass_kg: float = 1.9503
    #: Link length [m]: chosen (a uniform bar from the axis, shank-like).
    link_length_m: float = 0.45
    #: Distance of the load site from the axis [m]: chosen (a 2.5 kg mass clamped on the
    #: link); what it does to the loop is its inertia against the link's: docs/plant.md.
    load_arm_m: float = 0.15
    #: Pulley mass [kg]: chosen (aluminium, 40 mm x 50 mm).
    pulley_mass_kg: float = 0.3
    #: Gravity [m/s^2]; the rig is mounted flat (joint axis vertical, rig.xml), so it
    #: loads the bearing but exerts no torque on the joint.
    gravity_m_s2: float = 9.81
    # -- potentiometer and DAQ --------------------------------------------------------
    #: Electrical travel of the potentiometer [deg] (pamsim.hardware: Midori CP-20H).
    pot_travel_deg: float = POT_TRAVEL_DEG
    #: Potentiometer excitation [V] (pamsim.hardware), wiper at mid-travel at theta = 0.
    pot_excitation_v: float = POT_SUPPLY_V
    #: ADC input range +- [V] (pamsim.hardware: NI 9215).
    adc_range_v: float = ADC_RANGE_V
    #: ADC resolution [bit] (pamsim.hardware: NI 9215).
    adc_bits: int = ADC_BITS
    #: Input-referred noise [V rms]: assumed 0.5 mV (about 1.6 LSB with wiring pickup).
    adc_noise_v: float = 0.5e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("hysteresis_weights", "hysteresis_preslip_m"):
                if not all(math.isfinite(v) and v > 0 for v in value):
                    raise ConfigError(f"{f.name} must be positive numbers, got {value!r}")
                continue
            if not math.isfinite(value):
                raise ConfigError(f"{f.name} must be finite, got {value!r}")
            allow_zero = f.name in ("transport_delay_s", "hysteresis_frac", "hysteresis_scale",
                                    "joint_damping_nms_per_rad", "return_stiffness_nm_per_rad",
                                    "joint_frictionloss_nm", "tanh_friction_nm",
                                    "return_linear_share", "adc_noise_v", "gravity_m_s2",
                                    "tondu_k_rise", "muscle_damping_ns_per_m_mpa",
                                    "link_mass_kg",
                                    "cable_length_m")
            if value < 0 or (value == 0 and not allow_zero):
                raise ConfigError(f"{f.name} must be {'>= 0' if allow_zero else '> 0'}, "
                                  f"got {value!r}")
        self._check_ranges()
        if self.return_linear_share > 1.0:
            raise ConfigError(f"return_linear_share is a share of the spring and must be in "
                              f"[0, 1], got {self.return_linear_share!r}")
        if not math.isclose(sum(self.hysteresis_weights), 1.0, rel_tol=1e-9):
            raise ConfigError(f"hysteresis_weights are shares of the slip force and must sum "
                              f"to 1, got {self.hysteresis_weights!r}")
        if len(self.hysteresis_weights) > MAX_ELEMENTS:
            raise ConfigError(f"hysteresis_weights has {len(self.hysteresis_weights)} elements; "
                              f"the muscle plugin holds at most {MAX_ELEMENTS}")
        if len(self.hysteresis_weights) != len(self.hysteresis_preslip_m):
            raise ConfigError(f"hysteresis_weights ({len(self.hysteresis_weights)}) and "
                              f"hysteresis_preslip_m ({len(self.hysteresis_preslip_m)}) "
                              f"must have one entry per element")
        if not self.nominal_length_m < self.deflated_length_m:
            raise ConfigError(f"nominal_length_m={self.nominal_length_m!r} must be shorter "
                              f"than deflated_length_m={self.deflated_length_m!r}")
        if self.valve_tau_fill_s <= 0 or self.valve_tau_exhaust_s <= 0:
            raise ConfigError("valve time constants must be > 0 s")

    def _check_ranges(self) -> None:
        """The bounds physics sets, beyond the signs checked above."""
        # Tondu-Lopez force at rest ~ (3 cos^2 a0 - 1) / sin^2 a0: positive only below the
        # braid's neutral angle atan(sqrt 2) = 54.74 deg (Tondu & Lopez 2000); above it
        # the muscle lengthens under pressure instead of pulling
        neutral = math.degrees(math.atan(math.sqrt(2.0)))
        if not self.braid_angle_deg < neutral:
            raise ConfigError(f"braid_angle_deg must be below the braid's neutral angle "
                              f"{neutral:.2f} deg (a muscle with a steeper braid pushes "
                              f"instead of pulling), got {self.braid_angle_deg!r}")
        eps0 = (self.deflated_length_m - self.nominal_length_m) / self.deflated_length_m
        alpha = math.radians(self.braid_angle_deg)  # (1 - sqrt(b / a)) / k(p_max)
        k_max = self.tondu_k + self.tondu_k_rise * math.exp(-self.p_max_mpa
                                                            / self.tondu_k_pressure_mpa)
        eps_max = (1.0 - 1.0 / (math.sqrt(3.0) * math.cos(alpha))) / k_max
        if not eps_max > eps0:
            raise ConfigError(f"the muscles' free contraction at the valve's {self.p_max_mpa:g} "
                              f"MPa is {eps_max:.1%} (braid_angle_deg={self.braid_angle_deg!r}, "
                              f"tondu_k={self.tondu_k!r}, tondu_k_rise={self.tondu_k_rise!r}), "
                              f"not beyond the nominal {eps0:.1%} of Table 1's lengths: the "
                              f"muscles would be slack at every pressure")
        if self.hysteresis_frac > 1.0:
            raise ConfigError(f"hysteresis_frac is a share of the muscle force and must be in "
                              f"[0, 1], got {self.hysteresis_frac!r}")
        if self.transport_delay_s > MAX_TRANSPORT_DELAY_S:
            raise ConfigError(f"transport_delay_s must be at most {MAX_TRANSPORT_DELAY_S:g} s "
                              f"(a valve-and-tube delay; the rig's whole dead time is 110 ms), "
                              f"got {self.transport_delay_s!r}")
        bits = self.adc_bits
        if isinstance(bits, bool) or bits != int(bits) or not 1 <= bits <= 32:
            raise ConfigError(f"adc_bits must be a whole number of bits from 1 to 32, got "
                              f"{bits!r}")
        # the wiper swings +- half the excitation about mid-travel: it must fit the ADC,
        # and one step of the ADC must resolve the errors the paper reports (about 1 deg)
        if self.pot_excitation_v / 2.0 > self.adc_range_v:
            raise ConfigError(f"pot_excitation_v={self.pot_excitation_v!r} V swings the wiper "
                              f"+-{self.pot_excitation_v / 2.0:g} V, beyond the ADC's range "
                              f"adc_range_v=+-{self.adc_range_v!r} V")
        lsb_deg = 2.0 * self.adc_range_v / 2 ** int(bits) * self.pot_travel_deg \
            / self.pot_excitation_v
        if lsb_deg > MAX_LSB_DEG:
            raise ConfigError(f"the angle sensor resolves only {lsb_deg:.3g} deg (adc_range_v="
                              f"{self.adc_range_v!r}, adc_bits={bits!r}, pot_travel_deg="
                              f"{self.pot_travel_deg!r}, pot_excitation_v="
                              f"{self.pot_excitation_v!r}); at most {MAX_LSB_DEG:g} deg is "
                              f"needed to measure tracking errors of about a degree")
