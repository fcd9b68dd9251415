"""The paper's stiffness models: TSM (eq. 8/9), KCM (eq. 12) and DSM (eq. 13)."""
