"""cpt-policy-example: a scripted policy of cpt/PlumeTracing-v0 as the cpt layer ``upflow_cast``."""
