"""FMU script of the AirBearingVehicle: the tethered vehicle on the tilted granite table."""
import math

from fmu_runtime.model_slave import ModelSlave
from fmu_runtime.state_format import Record
from fmu_runtime.variables import boolean_output, parameter, real_input, real_output
from plant_fmu import vehicle
from plant_fmu.fmus import LENGTH_ON_THE_VEHICLE, planar_body_state


class AirBearingVehicle(ModelSlave):
    description = ("Air-bearing vehicle on a granite table tilted by beta (microgravity g' = g sin beta), "
                   "tethered to a wall through a 2 m tension-only tether and a linear spring; "
                   "planar rigid body with 3 degrees of freedom, integrated with RK4.")

    _defaults = vehicle.AirBearingVehicleParameters()
    # Domains (min, max): what a laboratory air-bearing vehicle on a tilted table can be, each bound an order
    # of magnitude or more beyond any testbed, and inside what the model's arithmetic carries (5e-324 kg or
    # 1e200 N.m.s/rad are no vehicle, and overflow).  Positive quantities get a positive lower bound.  Lengths
    # on the vehicle (offsets, the attach point) within +-LENGTH_ON_THE_VEHICLE.
    VARIABLES = (
        parameter("mass", _defaults.mass, "kg", "Vehicle mass m [kg]", min=1e-3, max=1e5),
        parameter("inertia", _defaults.inertia, "kg.m2", "Moment of inertia I about the mass center [kg.m2]",
                  min=1e-6, max=1e6),
        # from 0.02 arcsec to a vertical table (which the model refuses: no tether equilibrium)
        parameter("table_tilt", _defaults.table_tilt, "rad", "Tilt beta of the granite table [rad]",
                  min=1e-7, max=math.pi / 2),
        # from a small asteroid's surface gravity to ten times the Earth's
        parameter("gravity", _defaults.gravity, "m/s2", "Local gravity g [m/s2]", min=1e-3, max=1e2),
        parameter("tether_length", _defaults.tether_length, "m", "Length of the inextensible tether [m]",
                  min=1e-3, max=1e3),
        parameter("spring_stiffness", _defaults.spring_stiffness, "N/m", "Stiffness k of the tether spring [N/m]",
                  min=1e-6, max=1e9),
        parameter("spring_free_length", _defaults.spring_free_length, "m", "Free length of the tether spring [m]",
                  min=1e-6, max=1e3),
        parameter("cm_offset", _defaults.cm_offset, "m",
                  "Offset c of the actual mass center from the assumed one, Eq. (6) [m]", min=-LENGTH_ON_THE_VEHICLE, max=LENGTH_ON_THE_VEHICLE),
        parameter("attach_arm", _defaults.attach_arm, "m",
                  "Distance of the attach point from the mass center along the tether (0 as in Fig. 2) [m]",
                  min=-LENGTH_ON_THE_VEHICLE, max=LENGTH_ON_THE_VEHICLE),
        parameter("translational_damping", _defaults.translational_damping, "N.s/m",
                  "Viscous air-film damping of translation [N.s/m]",
                  min=0.0, max=1e6),
        parameter("rotational_damping", _defaults.rotational_damping, "N.m.s/rad",
                  "Viscous air-film damping of rotation [N.m.s/rad]",
                  min=0.0, max=1e6),
        parameter("disturbance_torque_psd", _defaults.disturbance_torque_psd, "N2.m2.s",
                  "Spectral density of a white disturbance torque (0: none) [N2.m2.s]", min=0.0, max=1e3),
        parameter("seed", _defaults.seed, None, "Seed of the disturbance-torque generator", kind="Integer",
                  min=0, max=2**31 - 1),
        # an attitude is an angle; no vehicle on air pads turns at 16 revolutions per second
        parameter("initial_attitude", _defaults.initial_attitude, "rad", "Attitude q at the start [rad]",
                  min=-math.pi, max=math.pi),
        parameter("initial_rate", _defaults.initial_rate, "rad/s", "Attitude rate at the start [rad/s]",
                  min=-100.0, max=100.0),
        parameter("max_step", _defaults.max_step, "s", "Largest internal RK4 step [s]", min=1e-6, max=1e3),
        real_input("attach_point", 0.0, "m", "Attach point r with respect to the assumed mass center [m]",
                   min=-LENGTH_ON_THE_VEHICLE, max=LENGTH_ON_THE_VEHICLE),
        # attitude and rate start at their parameters; the other outputs follow the equilibrium the model places
        # around the attach point at initialization
        real_output("attitude", "rad", "Attitude q with respect to the nominal tether direction [rad]", initial_inputs=()),
        real_output("rate", "rad/s", "Attitude rate dq/dt [rad/s]", initial_inputs=()),
        real_output("tension", "N", "Tether tension [N]", min=0.0),
        real_output("torque", "N.m", "Torque of the tether force about the mass center [N.m]"),
        real_output("x", "m", "Displacement of the mass center along the tether from equilibrium [m]"),
        real_output("y", "m", "Lateral position of the mass center [m]"),
        real_output("tether_angle", "rad", "Angle of the tether from the nominal direction [rad]",
                    min=-math.pi, max=math.pi),
        boolean_output("slack", "The tether is slack (zero tension)"),
    )
    INPUTS = ("attach_point",)
    MODEL_STATE = Record(planar_body_state(vehicle.AirBearingVehicle, VARIABLES))

    def make_model(self, parameters):
        return vehicle.AirBearingVehicle(vehicle.AirBearingVehicleParameters(**parameters), self.attach_point)
