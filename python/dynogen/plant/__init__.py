"""Plant of the DEP test bench: vehicle, tyre, road, driver, VCU, drive motors, bench shaft.

Written once against the `ops` namespace, like the controller: every per-step function
takes `ops` (default `dynogen.ops.FLOAT64`), so the same code runs on floats and is
traced into C; branches are selects, lookups bounded select chains, sin/cos/atan the
portable ones of `dynogen.elementary`. State passed explicitly as NamedTuples or
dicts; parameters from `params.plant_params(cfg)` (attribute access: a PlantParams, or
a model's parameter dict through `params.ParamView`).

  params            PlantParams, plant_params(cfg); the exact ZOH discretisation of the bench
  tables            scenario data as parameter tables (path, reference speed, adhesion map)
                    and their lookups
  dugoff            tyre forces (14), standard Dugoff form
  vehicle           3-DOF body (2)-(5), hub speeds (12), slip (13), wheels (1)
  road              Path (straight + cosine lane changes), ISO 3888-1 DLC, AdhesionMap
  driver            preview driver (6)-(11)
  vcu               torque split and anti-slip of the DEP under test; model "vcu"
  drive_motor       DM torque lag and limits; model "drive-motor"
  bench             DM - shaft - dyno of one bench side, encoder; model "bench"
  theoretical_load  (16)-(22) and the exact shaft load of the vehicle model
  dvrrt             the driver-vehicle-road real-time model; model "dvrrt"
"""
