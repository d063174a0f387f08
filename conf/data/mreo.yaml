# The real MREO processed pickles: `python -m mrbench data=mreo data.root=/path/to/processed`.
source: mreo
root: ???
objects_per_material: 12
touches_per_object: 100
seed: 0
