"""Reports: the thesis reproduction's, a sweep's and a tuning's, in Markdown and self-contained HTML."""
