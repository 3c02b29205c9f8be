"""The car around the convertor: drive cycles, tank, regulator, drivetrain, driver, range
(docs/theory/vehicle.md). The compiled equations of the composed model live in
``alpc.model.vehicle_system``; this package prepares their inputs and reads their outputs."""
