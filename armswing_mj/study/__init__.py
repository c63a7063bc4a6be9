"""The paper's study: configuration, plan, row storage, execution and report (docs/spec.md section 5)."""
