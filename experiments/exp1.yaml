schema_version: 1
name: exp1
description: >
  Experiment 1 (Section 4): the kinematically optimal TSM controller (3.12)-(3.13), which also
  minimises A, against the same controller without the objective, (3.25)-(3.26).
include: paper_base.yaml
cases:
  eq3.12-3.13: {controller: {kind: tsm}}
  eq3.25-3.26: {controller: {kind: tsm, objective: false}}
