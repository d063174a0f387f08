# The embedded MREO simulator (default): 6 materials x 12 objects x 100 touches.
source: simulated
root: null
objects_per_material: 12
touches_per_object: 100
seed: 0
