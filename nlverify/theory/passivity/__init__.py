"""Passivity: storage functions of EL, control-affine and LTI plants (Prop. 1, the KYP lemma)."""
