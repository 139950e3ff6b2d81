"""The physical models shared by the environments and the solvers (each written once)."""

from envs.models.visco_elastic import ViscoElasticJoint

__all__ = ["ViscoElasticJoint"]
