"""Plant of the DEP test bench: vehicle, tyre, road, driver, VCU, drive motors, bench shaft.

Plain Python floats and `math` in every per-step function; state passed explicitly as
NamedTuples; every parameter from `params.plant_params(cfg)`.

  params            PlantParams, plant_params(cfg)
  dugoff            tyre forces (14), standard Dugoff form
  vehicle           3-DOF body (2)-(5), hub speeds (12), slip (13), wheels (1)
  road              Path (straight + cosine lane changes), ISO 3888-1 DLC, AdhesionMap
  driver            preview driver (6)-(11)
  vcu               torque split and anti-slip of the DEP under test
  drive_motor       DM torque lag and limits
  bench             DM - shaft - dyno of one bench side, encoder
  theoretical_load  (16)-(22) and the exact shaft load of the vehicle model
"""
