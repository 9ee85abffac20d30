# only a comment
---
