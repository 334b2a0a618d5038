"""Declare-Source of cpt: SIZ_T (Li et al.), the JOE 2005 rule and a refined declarator."""

__version__ = "0.1.0"
