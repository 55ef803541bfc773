"""Physical label bank (DMA): the Eq. 1 QP, completion, reflection, events, files."""
