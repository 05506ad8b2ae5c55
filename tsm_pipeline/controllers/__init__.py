"""The controller kinds, each declared in one module (schema, record, law hook, needs, label, colour), and
their registry (``controllers.registry``). Pure declarations: importing them imports no numba.
"""
