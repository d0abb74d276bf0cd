# A sharded Tessera synthesis as a Kubernetes Indexed Job (8 shards), then a merge Job.
# Both mount the same ReadWriteMany volume `tessera-work` and run in it (`workingDir`: the
# problem file at its top, the parts in `parts/`; the mount point is the container's, any
# absolute path the image allows). Apply the shard Job, wait for it
# (`kubectl wait --for=condition=complete job/tessera-shards`), then apply the merge Job.
# A part already in `parts/` is skipped, so a failed index can simply be retried.
apiVersion: batch/v1
kind: Job
metadata:
  name: tessera-shards
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: tessera:latest # an image with the tessera binary on its PATH
          command: ["sh", "-c"]
          args:
            - tessera synth problem.toml --shard ${JOB_COMPLETION_INDEX}/8 -o parts --quiet
          resources:
            requests: { cpu: "2", memory: 4Gi }
          workingDir: /tessera-work
          volumeMounts: [{ name: work, mountPath: /tessera-work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: tessera-work }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: tessera-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: tessera:latest
          command: ["sh", "-c"]
          args:
            - tessera merge parts/*.shard-*-of-8.cbor -o . --format cbor
          resources:
            requests: { cpu: "2", memory: 8Gi }
          workingDir: /tessera-work
          volumeMounts: [{ name: work, mountPath: /tessera-work }]
      volumes:
        - name: work
          persistentVolumeClaim: { claimName: tessera-work }
