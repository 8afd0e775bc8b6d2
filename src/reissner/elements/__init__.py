"""The elements: data, strains, energy and mass (vectorised over elements); their forces and tangents are the
compiled kernels of the ``*_numba`` modules."""

from reissner.elements.linear import AlgorithmicForce as AlgorithmicForce
from reissner.elements.linear import ElementData as ElementData
from reissner.elements.linear import consistent_mass as consistent_mass
from reissner.elements.linear import element_strains as element_strains
from reissner.elements.linear import strain_energy as strain_energy
