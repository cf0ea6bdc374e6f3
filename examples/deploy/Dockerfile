# The monitor's image: smdl with its monitor and PostgreSQL extras, as an unprivileged user.
FROM python:3.11-slim
ARG SMDL="smdl-robot[monitor,postgres]"
RUN pip install --no-cache-dir "$SMDL"
USER nobody
EXPOSE 8765
ENTRYPOINT ["smdl", "monitor"]
