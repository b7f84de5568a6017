"""Reproductions of published studies: :mod:`lftid.studies.uav`, the paper's section VI."""
