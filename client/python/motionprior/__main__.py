"""python3 -m motionprior: generates the stubs when they are not there yet (the import does) and prints their
folder, e.g. before a checkout becomes read-only."""

from motionprior import stubs

print(stubs.generate())
