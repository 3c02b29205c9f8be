"""The default car on the urban part of WLTC class 1, with the ideal and the real gas tank.

    python examples/drive_city_car.py

Prints air per km, tank exergy per km and the chain's efficiency for both gas models: the ideal gas
overstates how much air a 30 MPa tank holds (about 10 %), not how much a km takes.
"""
from alpc.parameters import load_parameter_set
from alpc.vehicle.cycles import DriveCycle, load_cycle
from alpc.vehicle.drive import drive
from alpc.vehicle.summary import drive_summary


def main(seconds: float = 300.0):
    full = load_cycle("wltc-class1")
    keep = full.time <= seconds
    cycle = DriveCycle(f"wltc-class1 0-{seconds:g} s", full.time[keep], full.speed[keep], full.source)
    rows = []
    for gas in ("ideal", "real"):
        pset = load_parameter_set("city-car").with_values({"tank.gas_model": gas})
        s = drive_summary(drive(pset, cycle))
        rows.append((gas, s))
        print(f"{gas:5s}: {s['distance_km']:.2f} km, tank {s['tank_initial_air_kg']:.1f} kg, "
              f"{s['air_per_km_g']:.0f} g/km, {s['Wh_per_km']:.0f} Wh/km tank exergy, "
              f"{s['wheel_Wh_per_km']:.0f} Wh/km at the wheels, chain efficiency "
              f"{s['efficiencies']['wheel_work_per_tank_exergy_used']:.1%}")
    return rows


if __name__ == "__main__":
    main()
